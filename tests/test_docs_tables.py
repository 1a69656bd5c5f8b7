"""The documentation's results tables are made from the results files when the site is built."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("results_tables", ROOT / "docs" / "hooks" / "results_tables.py")
hook = importlib.util.module_from_spec(spec)
spec.loader.exec_module(hook)


def test_a_task_table_holds_its_results_files_rates() -> None:
    results = json.loads((ROOT / "benchmarks" / "results" / "lift_table1.json").read_text())
    table = hook.table_of("lift_table1").splitlines()
    header = [c.strip() for c in table[0].strip("|").split("|")]
    assert header[1:] == ["base π0", "grid", "standard (random)", "vantage", "vantage, composite", "VR-1", "VR-8"]
    over = [c.strip() for c in table[2].strip("|").split("|")]
    cell = results["tables"]["table1"]["cells"][1][0]  # over Θ, base
    assert over[0] == f"over Θ ({cell['trials']} rollouts)"
    assert over[1] == f"{100 * cell['successes'] / cell['trials']:.1f}"
    vr8 = results["tables"]["table2"]["cells"][1][2]
    assert over[-1] == f"{100 * vr8['successes'] / vr8['trials']:.1f}"


def test_the_quickstart_table_and_a_page_marker() -> None:
    page = "before\n<!-- results-table: quickstart -->\nafter"
    out = hook.on_page_markdown(page, None, None, None)
    assert out.startswith("before\n| column |") and out.endswith("\nafter") and "| VR-4 |" in out
    with pytest.raises(ValueError, match=r"no results file nothing\.json"):
        hook.on_page_markdown("<!-- results-table: nothing -->", None, None, None)
