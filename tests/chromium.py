"""Open a page in headless Chromium and report what a person would see go wrong: images that did not
load, console errors, uncaught exceptions. It speaks the Chrome DevTools Protocol over
``--remote-debugging-pipe`` (JSON messages ending in NUL on file descriptors 3 and 4), so it needs no
driver and no Python package beyond the standard library."""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import select
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

BINARIES = ("chromium", "chromium-browser", "google-chrome")

_PAGE_FACTS = """JSON.stringify({
  images: Array.from(document.images).map(i => ({src: i.getAttribute('src'), complete: i.complete,
                                                 width: i.naturalWidth, height: i.naturalHeight,
                                                 bottom: i.getBoundingClientRect().bottom + window.scrollY})),
  tables: document.querySelectorAll('table').length,
  rows: document.querySelectorAll('table tr').length,
  title: document.title,
  headline: (e => e ? {text: e.innerText, bottom: e.getBoundingClientRect().bottom + window.scrollY,
                       top: e.getBoundingClientRect().top + window.scrollY} : null)(
    document.getElementById('headline')),
})"""
#: the window a page is laid out in (CSS pixels): a laptop screen
VIEWPORT = {"width": 1280, "height": 1000, "deviceScaleFactor": 1, "mobile": False}


def find_chromium() -> str | None:
    """The path of a Chromium binary, or None."""
    return next((path for name in BINARIES if (path := shutil.which(name))), None)


@dataclass
class PageReport:
    """What loading one page showed."""

    images: list[dict[str, Any]]
    tables: int
    rows: int
    title: str
    errors: list[str] = field(default_factory=list)
    #: the page's element ``#headline``: its text and where it starts and ends (CSS pixels from the top)
    headline: dict[str, Any] | None = None

    @property
    def broken_images(self) -> list[str]:
        return [i["src"] for i in self.images if not i["complete"] or i["width"] == 0]


class _Pipe:
    def __init__(self, commands: int, replies: int) -> None:
        self.commands, self.replies, self.buffer, self.next_id = commands, replies, b"", 0
        self.events: list[dict[str, Any]] = []

    def send(self, method: str, params: dict | None = None, session: str | None = None) -> int:
        self.next_id += 1
        message = {"id": self.next_id, "method": method, "params": params or {}}
        if session:
            message["sessionId"] = session
        os.write(self.commands, json.dumps(message).encode() + b"\0")
        return self.next_id

    def receive(self, deadline: float) -> dict[str, Any]:
        while b"\0" not in self.buffer:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self.replies], [], [], left)[0]:
                raise TimeoutError("Chromium did not answer in time")
            chunk = os.read(self.replies, 1 << 16)
            if not chunk:
                raise ConnectionError("Chromium closed the pipe")
            self.buffer += chunk
        message, self.buffer = self.buffer.split(b"\0", 1)
        return json.loads(message)

    def call(self, method: str, params: dict | None = None, session: str | None = None, timeout: float = 30) -> dict:
        wanted, deadline = self.send(method, params, session), time.monotonic() + timeout
        while True:
            message = self.receive(deadline)
            if message.get("id") == wanted:
                if "error" in message:
                    raise RuntimeError(f"{method}: {message['error']}")
                return message.get("result", {})
            self.events.append(message)

    def wait_for(self, method: str, session: str, timeout: float = 30) -> None:
        deadline = time.monotonic() + timeout
        if any(e.get("method") == method and e.get("sessionId") == session for e in self.events):
            return
        while True:
            message = self.receive(deadline)
            self.events.append(message)
            if message.get("method") == method and message.get("sessionId") == session:
                return


def _errors(events: list[dict[str, Any]]) -> list[str]:
    out = []
    for event in events:
        method, params = event.get("method"), event.get("params", {})
        if method == "Runtime.exceptionThrown":
            out.append(f"exception: {params['exceptionDetails'].get('text')}")
        elif method == "Runtime.consoleAPICalled" and params.get("type") in ("error", "assert"):
            out.append("console: " + " ".join(str(a.get("value", a.get("description"))) for a in params["args"]))
        elif method == "Log.entryAdded" and params["entry"].get("level") == "error":
            entry = params["entry"]
            out.append(f"log: {entry.get('text')} {entry.get('url', '')}".strip())
    return out


def load_page(page: Path, binary: str, timeout: float = 60) -> PageReport:
    """Load ``page`` (a local file) in headless Chromium; what it showed."""
    command_read, command_write = os.pipe()
    reply_read, reply_write = os.pipe()

    def wire_fds() -> None:  # in the child: fd 3 reads the commands, fd 4 writes the replies
        high_read = fcntl.fcntl(command_read, fcntl.F_DUPFD_CLOEXEC, 10)  # out of the way of 3 and 4 first
        high_write = fcntl.fcntl(reply_write, fcntl.F_DUPFD_CLOEXEC, 10)
        os.dup2(high_read, 3)
        os.dup2(high_write, 4)

    with tempfile.TemporaryDirectory(prefix="chromium-") as profile:
        browser = subprocess.Popen(
            [binary, "--headless=new", "--remote-debugging-pipe", "--no-sandbox", "--disable-gpu",
             "--no-first-run", "--no-default-browser-check", f"--user-data-dir={profile}", "about:blank"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            preexec_fn=wire_fds, close_fds=False,  # Python's own descriptors are not inheritable (PEP 446)
        )  # fmt: skip
        os.close(command_read)
        os.close(reply_write)
        pipe = _Pipe(command_write, reply_read)
        try:
            target = pipe.call("Target.createTarget", {"url": "about:blank"}, timeout=timeout)["targetId"]
            session = pipe.call("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
            for domain in ("Page", "Runtime", "Log"):
                pipe.call(f"{domain}.enable", session=session)
            pipe.call("Emulation.setDeviceMetricsOverride", VIEWPORT, session=session)
            pipe.events.clear()
            pipe.call("Page.navigate", {"url": page.resolve().as_uri()}, session=session)
            pipe.wait_for("Page.loadEventFired", session, timeout=timeout)
            facts = pipe.call("Runtime.evaluate", {"expression": _PAGE_FACTS, "returnByValue": True}, session=session)
            seen = json.loads(facts["result"]["value"])
            time.sleep(0.2)  # late console messages
            while select.select([reply_read], [], [], 0)[0]:
                try:
                    pipe.events.append(pipe.receive(time.monotonic() + 1))
                except (TimeoutError, ConnectionError):
                    break
            report = PageReport(seen["images"], seen["tables"], seen["rows"], seen["title"], _errors(pipe.events),
                                seen["headline"])  # fmt: skip
            with contextlib.suppress(TimeoutError, ConnectionError, RuntimeError):
                pipe.call("Browser.close", timeout=5)
            return report
        finally:
            os.close(command_write)
            os.close(reply_read)
            try:
                browser.wait(timeout=10)
            except subprocess.TimeoutExpired:
                browser.kill()
                browser.wait()
