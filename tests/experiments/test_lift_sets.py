"""The K-view comparison's report: each column's over-Θ cell, its K, and the figure of both."""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "experiments" / "lift_sets"))

from lift_sets import RESULTS, TABLE1_REFERENCES, k_figure, k_of, over_theta  # noqa: E402
from vantage.pipeline.config import load_config  # noqa: E402


def test_the_lift_tables_references_are_read_with_their_k() -> None:
    cells = over_theta(json.loads((RESULTS / "lift_table1.json").read_text())["tables"])
    assert set(TABLE1_REFERENCES) <= set(cells)
    assert (cells["vr8"]["successes"], cells["vr8"]["trials"]) == (73, 104)  # table 2's VR-8: 70.2%
    assert cells["base"]["successes"] == 7


def test_every_compared_column_has_its_k() -> None:
    cfg = load_config(ROOT / "configs" / "lift_cpu_sets.yaml")
    entries = {e.name: e for e in cfg.entries()}
    assert {name: k_of(name, entries) for name in ("vr2", "cover4", "vset1", "grid4_50")} == {
        "vr2": 2, "cover4": 4, "vset1": 1, "grid4_50": 4,
    }  # fmt: skip
    assert k_of("base", entries) is None


def test_the_figure_is_drawn(tmp_path) -> None:
    cell = {"successes": 20, "trials": 104, "mean": 20 / 104, "low": 0.13, "high": 0.28}
    path = tmp_path / "k.png"
    k_figure([("vr2", 2, cell), ("cover2", 2, cell), ("vr8 (table)", 8, cell)], cell, path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
