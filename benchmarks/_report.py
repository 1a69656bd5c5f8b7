"""Shared by the benchmark scripts: machine facts, and writing results and a named section of BENCHMARKS.md."""

from __future__ import annotations

import argparse
import fcntl
import json
import os
import platform
import re
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from vantage.fileio import atomic_path, write_json

ROOT = Path(__file__).resolve().parents[1]
BENCHMARKS_MD = ROOT / "BENCHMARKS.md"
RESULTS = ROOT / "benchmarks" / "results"


def machine() -> dict[str, object]:
    """What the numbers were measured on (no host names or paths)."""
    return {
        "cpu_count": os.cpu_count(),
        "processor": platform.processor() or platform.machine(),
        "python": platform.python_version(),
        "mujoco_gl": os.environ.get("MUJOCO_GL", ""),
    }


def reproduce_command(script: str, parser: argparse.ArgumentParser, args: argparse.Namespace) -> str:
    """The command line that reproduces a run: the script and every option not at its default."""
    options = []
    for key, value in vars(args).items():
        if value != parser.get_default(key):
            flag = f"--{key.replace('_', '-')}"
            options.append(flag if value is True else f"{flag} {value}")
    return " ".join([f".venv/bin/python benchmarks/{script}", *options])


def merge_result(path: Path, group: str, name: str, record: dict[str, Any]) -> dict[str, Any]:
    """Put ``record`` as ``name`` in ``group`` of the results file at ``path`` with this machine's facts,
    and return the whole file. It is read again just before the write, so a result another run merged
    while this one measured is kept."""
    stored = json.loads(path.read_text()) if path.exists() else {}
    stored.setdefault(group, {})[name] = record
    stored["machine"] = machine()
    write_json(path, stored)
    return stored


def update_section(name: str, markdown: str) -> None:
    """Replace (or append) the block between ``<!-- name:begin -->`` and ``<!-- name:end -->``."""
    begin, end = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
    block = f"{begin}\n{markdown.strip()}\n{end}"
    text = BENCHMARKS_MD.read_text() if BENCHMARKS_MD.exists() else "# Benchmarks\n"
    pattern = re.compile(re.escape(begin) + r".*?" + re.escape(end), re.S)
    text = pattern.sub(lambda _: block, text) if pattern.search(text) else text.rstrip() + "\n\n" + block + "\n"
    with atomic_path(BENCHMARKS_MD) as tmp:
        tmp.write_text(text)


def publish(
    section: str,
    script: str,
    result: dict[str, Any],
    markdown: Callable[[dict[str, Any], str], str],
    parser: argparse.ArgumentParser,
    args: argparse.Namespace,
) -> None:
    """Write ``results/<section>.json``, replace BENCHMARKS.md's ``section`` with ``markdown(result,
    command)`` (``command``: the run's own reproduce line) and print that section."""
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
