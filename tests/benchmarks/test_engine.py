"""The engine benchmark: its arms as written on the command line, and CPU time that counts worker processes."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))

from engine import cpu_seconds_so_far, parse_arm  # noqa: E402


@pytest.mark.parametrize(
    ("text", "arm"),
    [
        ("1:full:robosuite", (1, "full", "robosuite", 1)),
        ("8:faces50", (8, "faces50", "lean", 1)),
        ("8:faces50:lean", (8, "faces50", "lean", 1)),
        ("8:faces50:lean:2", (8, "faces50", "lean", 2)),
    ],
)
def test_an_arm_leaves_out_control_and_workers(text, arm):
    assert parse_arm(text) == arm


@pytest.mark.parametrize("text", ["8", "0:full", "8:faces50:lean:0", "8:nope", "8:full:fast", "1:full:lean:2:3"])
def test_a_bad_arm_is_one_line_naming_the_form(text):
    with pytest.raises(SystemExit, match=r"write N:profile\[:control\[:workers\]\]"):
        parse_arm(text)


def test_cpu_time_counts_worker_processes_that_have_ended():
    before, process_before = cpu_seconds_so_far(), time.process_time()
    busy = "import time\nt = time.process_time()\nwhile time.process_time() - t < 0.3: pass"
    subprocess.run([sys.executable, "-c", busy], check=True)
    assert time.process_time() - process_before < 0.2  # the work was the child's
    assert cpu_seconds_so_far() - before >= 0.3
