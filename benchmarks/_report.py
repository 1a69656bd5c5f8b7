"""Shared by the timing scripts here and the experiments (``experiments/<name>/``, which put this folder on their
``sys.path``): machine facts, a success count as text, and writing results and a named section of the benchmark
pages (``docs/benchmarks/*.md``, one page per topic)."""

from __future__ import annotations

import argparse
import fcntl
import json
import math
import os
import platform
import re
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from vantage.fileio import atomic_path, write_json
from vantage.intervals import wilson_interval

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
#: the folder of the benchmark pages, one Markdown page per topic
PAGES = ROOT / "docs" / "benchmarks"
#: the page a section not yet on any page is appended to: by its name, else by the longest prefix of it
#: named here; anything else goes to ``DEFAULT_PAGE``
PAGE_OF_SECTION = {
    "render": "rendering-and-data.md",
    "data": "rendering-and-data.md",
    "lerobot": "rendering-and-data.md",
    "optimizer": "optimizer.md",
    "bo_step": "optimizer.md",
    "sample_efficiency": "optimizer.md",
    "composite": "optimizer.md",
    "set_replay": "optimizer.md",
    "plan_replay": "optimizer.md",
    "selection_rules": "optimizer.md",
    "landscape_replay": "optimizer.md",
    "policies": "policies.md",
    "capability": "policies.md",
    "memorize": "policies.md",
    "train_step": "policies.md",
    "precision": "policies.md",
    "batch_loading": "policies.md",
    "imitation_gap": "policies.md",
    "task_pi0": "policies.md",
    "finetune": "fine-tuning.md",
    "task_finetune": "fine-tuning.md",
    "default_view": "fine-tuning.md",
    "evaluation": "evaluation.md",
    "engine": "evaluation.md",
    "control_step": "evaluation.md",
    "scene_design": "evaluation.md",
    "search_prediction": "evaluation.md",
    "quickstart": "tasks.md",
    "lift_table1": "tasks.md",
    "can_table1": "tasks.md",
    "square_table1": "tasks.md",
    "tasks_table1": "tasks.md",
    "lift_sets": "tasks.md",
    "landscape_": "tasks.md",
}
DEFAULT_PAGE = "index.md"


def machine() -> dict[str, object]:
    """What the numbers were measured on (no host names or paths)."""
    return {
        "cpu_count": os.cpu_count(),
        "processor": platform.processor() or platform.machine(),
        "python": platform.python_version(),
        "mujoco_gl": os.environ.get("MUJOCO_GL", ""),
    }


def script_path(script: str) -> str:
    """Where ``script`` (a file name) lives, from the repository root: ``experiments/<its stem>/<script>`` for an
    experiment, else ``benchmarks/<script>`` (a timing script)."""
    moved = Path("experiments") / Path(script).stem / script
    return moved.as_posix() if (ROOT / moved).is_file() else f"benchmarks/{script}"


def reproduce_command(script: str, parser: argparse.ArgumentParser, args: argparse.Namespace) -> str:
    """The command line that reproduces a run: the script and every option not at its default."""
    options = []
    for key, value in vars(args).items():
        if value != parser.get_default(key):
            flag = f"--{key.replace('_', '-')}"
            options.append(flag if value is True else f"{flag} {value}")
    return " ".join([f".venv/bin/python {script_path(script)}", *options])


def two_proportion_z(a: dict[str, int], b: dict[str, int]) -> float:
    """z of the pooled two-proportion test of a's rate against b's (negative: a is lower)."""
    p1, p2 = a["successes"] / a["trials"], b["successes"] / b["trials"]
    pooled = (a["successes"] + b["successes"]) / (a["trials"] + b["trials"])
    se = math.sqrt(pooled * (1 - pooled) * (1 / a["trials"] + 1 / b["trials"]))
    return 0.0 if se == 0 else (p1 - p2) / se


def fmt(count: dict[str, int] | None) -> str:
    """A success count as ``s/n = r% [low, high]`` (95% Wilson interval), or a dash where there is none."""
    if not count:
        return "–"
    rate = count["successes"] / count["trials"]
    low, high = wilson_interval(rate, count["trials"])
    return f"{count['successes']}/{count['trials']} = {100 * rate:.0f}% [{100 * low:.0f}, {100 * high:.0f}]"


def merge_result(path: Path, group: str, name: str, record: dict[str, Any]) -> dict[str, Any]:
    """Put ``record`` as ``name`` in ``group`` of the results file at ``path`` with this machine's facts,
    and return the whole file. It is read again just before the write, so a result another run merged
    while this one measured is kept."""
    stored = json.loads(path.read_text()) if path.exists() else {}
    stored.setdefault(group, {})[name] = record
    stored["machine"] = machine()
    write_json(path, stored)
    return stored


def page_of_section(name: str) -> str:
    """The page (a file name in the pages folder) a new section ``name`` is appended to: ``PAGE_OF_SECTION``
    by the name itself, else by the longest prefix of it that the mapping names, else ``DEFAULT_PAGE``."""
    prefixes = [key for key in PAGE_OF_SECTION if name.startswith(key)]
    return PAGE_OF_SECTION[max(prefixes, key=len)] if prefixes else DEFAULT_PAGE


def _fences(lines: list[str]) -> Iterator[tuple[str, bool]]:
    """Each line with whether it lies inside a fenced code block (the fence lines count as inside)."""
    inside = False
    for line in lines:
        fence = line.lstrip().startswith(("```", "~~~"))
        yield line, inside or fence
        inside ^= fence


def _heading_level(markdown: str) -> int | None:
    """The level of the first Markdown heading outside code blocks, or None where there is none."""
    for line, in_code in _fences(markdown.splitlines()):
        match = re.match(r"(#{1,6}) ", line)
        if match and not in_code:
            return len(match.group(1))
    return None


def _shift_headings(markdown: str, by: int) -> str:
    """Every heading outside code blocks ``by`` levels deeper (or shallower, kept within 1–6)."""
    lines = []
    for line, in_code in _fences(markdown.splitlines()):
        match = re.match(r"(#{1,6}) ", line)
        if match and not in_code:
            level = min(6, max(1, len(match.group(1)) + by))
            line = "#" * level + line[len(match.group(1)) :]
        lines.append(line)
    return "\n".join(lines)


def _relative_to_page(markdown: str) -> str:
    """Links the scripts write from the repository root into ``docs/`` (``](docs/x.png)``), made relative to
    a page in ``docs/benchmarks/`` (``](../x.png)``), so that the documentation build resolves them."""
    return re.sub(r"\]\(docs/", "](../", markdown)


def update_section(name: str, markdown: str, pages: Path | None = None) -> None:
    """Replace the block between ``<!-- name:begin -->`` and ``<!-- name:end -->`` on whichever page of
    ``pages`` (default ``PAGES``, ``docs/benchmarks/``) holds it, or append it to the page
    ``page_of_section(name)`` names where no page holds it yet.

    A replaced block keeps the heading level its page gives it (a script's ``##`` section that the page
    sets as a ``###`` sub-section stays one), and links into ``docs/`` are made relative to the page. The
    page is written atomically; a block found on two pages is an error (which one is current?)."""
    pages = PAGES if pages is None else Path(pages)
    begin, end = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
    pattern = re.compile(re.escape(begin) + r".*?" + re.escape(end), re.S)
    body = _relative_to_page(markdown.strip())
    holding = [page for page in sorted(pages.glob("*.md")) if pattern.search(page.read_text())]
    if len(holding) > 1:
        raise ValueError(f"section {name!r} is on more than one page: {', '.join(p.name for p in holding)}")
    if holding:
        page = holding[0]
        text = page.read_text()
        old = pattern.search(text).group(0)[len(begin) : -len(end)]
        was, now = _heading_level(old), _heading_level(body)
        if was is not None and now is not None and was != now:
            body = _shift_headings(body, was - now)
        block = f"{begin}\n{body}\n{end}"
        text = pattern.sub(lambda _: block, text, count=1)
    else:
        page = pages / page_of_section(name)
        block = f"{begin}\n{body}\n{end}"
        text = page.read_text() if page.exists() else ""
        text = (text.rstrip() + "\n\n" if text.strip() else "") + block + "\n"
    with atomic_path(page) as tmp:
        tmp.write_text(text)


def publish(
    section: str,
    script: str,
    result: dict[str, Any],
    markdown: Callable[[dict[str, Any], str], str],
    parser: argparse.ArgumentParser,
    args: argparse.Namespace,
) -> None:
    """Write ``results/<section>.json``, replace the benchmark pages' ``section`` with ``markdown(result,
    command)`` (``command``: the run's own reproduce line; see ``update_section``) and print that section."""
    write_json(RESULTS / f"{section}.json", result)
    text = markdown(result, reproduce_command(script, parser, args))
    update_section(section, text)
    print(text)


@contextmanager
def locked(path: Path) -> Iterator[None]:
    """An exclusive lock on a file beside ``path``: processes that merge into one results file take turns."""
    with open(path.with_suffix(".lock"), "w") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)
