"""The benchmark scripts' shared results file: a merge keeps what other runs wrote meanwhile."""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))

from _report import merge_result  # noqa: E402


def test_a_merge_keeps_other_runs_results_and_replaces_its_own(tmp_path: Path) -> None:
    path = tmp_path / "results.json"
    merge_result(path, "arms", "a", {"successes": 1})
    # another run merged into the same file while this one measured
    merge_result(path, "arms", "b", {"successes": 2})
    merge_result(path, "probes", "c", {"successes": 3})
    stored = merge_result(path, "arms", "a", {"successes": 4})
    assert stored == json.loads(path.read_text())
    assert stored["arms"] == {"a": {"successes": 4}, "b": {"successes": 2}}
    assert stored["probes"] == {"c": {"successes": 3}}
    assert stored["machine"]["cpu_count"] >= 1
    assert [p.name for p in tmp_path.iterdir()] == ["results.json"], "a temporary file was left behind"
