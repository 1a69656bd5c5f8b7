"""The `vantage` command as the CLI tests run it: a subprocess, and the one-line error every bad input gets."""

from __future__ import annotations

import subprocess
import sys


def vantage(*args: str, check: bool = False) -> subprocess.CompletedProcess:
    """``vantage ARGS…`` in a subprocess (``check``: it must exit 0)."""
    result = subprocess.run([sys.executable, "-m", "vantage.cli.main", *args], capture_output=True, text=True)
    if check:
        assert result.returncode == 0, result.stderr
    return result


def assert_one_line_error(result: subprocess.CompletedProcess, needle: str) -> None:
    """Exit code 2 and one line on stderr that holds ``needle``."""
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], result.stderr
