"""Table 1 per task: the paper's numbers for the task, and the three tasks side by side from stored results."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "experiments" / "table1"))

from table1 import (  # noqa: E402
    PAPER_TABLE1,
    measured_cell,
    only_entries,
    paper_table,
    recorded_note,
    reused_note,
    summary_markdown,
)
from vantage.pipeline.config import config_from_dict, load_config  # noqa: E402

LIFT = json.loads((ROOT / "benchmarks" / "results" / "lift_table1.json").read_text())


def test_a_family_the_paper_ran_gets_its_own_rows_and_act_gets_every_group():
    bc = paper_table("PickPlaceCan", "bc")
    assert "BC, over Θ | 0.8 | 1.0 | 2.5 | 3.9 |" in bc and "Diffusion" not in bc
    act = paper_table("PickPlaceCan", "act")
    assert all(f"{group}, default view" in act for group in ("BC", "Diffusion", "BCT"))
    assert "Diffusion, over Θ | 37.0 | 22.1 | 66.1 | 83.2 |" in act


def test_a_stored_cell_reads_as_its_mean_and_interval_and_a_missing_column_as_a_dash():
    table = LIFT["tables"]["table1"]
    column, row = table["columns"].index("base"), table["rows"].index("over Θ")
    cell = table["cells"][row][column]
    text = measured_cell(table, "over Θ", "base")
    assert text == f"{100 * cell['mean']:.1f} [{100 * cell['low']:.0f}, {100 * cell['high']:.0f}]"
    assert measured_cell(table, "over Θ", "no_such_column") == "–"


def test_the_summary_sets_each_stored_task_beside_the_papers_row_and_names_the_rest():
    text = summary_markdown({"Lift": LIFT})
    lift_rows = [line for line in text.splitlines() if line.startswith("| Lift (`bc`)")]
    assert [line.split(" | ")[1] for line in lift_rows] == ["default view", "over Θ", "dynamic"]
    paper = " / ".join(f"{c:.1f}" for c in PAPER_TABLE1["Lift"]["BC"]["over Θ"])
    assert lift_rows[1].endswith(f"BC: {paper} |")
    assert measured_cell(LIFT["tables"]["table1"], "over Θ", "vantage") in lift_rows[1]
    assert "Not run yet: PickPlaceCan, NutAssemblySquare." in text
    assert "Not run yet" not in summary_markdown({task: LIFT for task in PAPER_TABLE1})


def test_only_keeps_the_named_compare_entries_in_the_configs_order_and_refuses_an_unknown_name():
    cfg = load_config(ROOT / "configs" / "lift_cpu_sets.yaml")
    assert only_entries(cfg, None) is cfg
    kept = only_entries(cfg, "grid4, vr2")
    assert [e.name for e in kept.entries()] == ["vr2", "grid4"]
    assert kept.study == cfg.study and kept.demos == cfg.demos  # the same jobs, so the same keys
    with pytest.raises(SystemExit, match="no compare entry named vr3: choose from vr2, grid2"):
        only_entries(cfg, "vr2,vr3")
    with pytest.raises(SystemExit, match="has no compare list"):
        only_entries(config_from_dict({"name": "one", "study": {"strategy": "grid"}}), "vr2")


def test_a_table_reading_a_recorded_landscape_says_so_and_one_that_does_not_says_nothing():
    can = load_config(ROOT / "configs" / "can_cpu_table1.yaml")
    lift = load_config(ROOT / "configs" / "lift_cpu_table1.yaml")
    assert recorded_note(lift) == ""
    note = recorded_note(can)
    assert f"`{can.study.recorded}`" in note and "in that sum" in note


def test_the_reused_note_names_a_given_checkpoint_and_what_was_found_by_key():
    can = load_config(ROOT / "configs" / "can_cpu_table1.yaml")
    lift = load_config(ROOT / "configs" / "lift_cpu_table1.yaml").model_copy(
        update={"policy": can.policy.model_copy(update={"checkpoint": None})}
    )
    assert reused_note(lift, {"demos": 1.0, "train": 2.0}) == ""
    assert reused_note(lift, {"demos": 1.0}) == " π0 was found by key, made earlier by the same job (see Policies)."
    both = reused_note(lift, {"render": 1.0})
    assert both.startswith(" The demonstrations and π0 were found by key")
    given = reused_note(can, {"demos": 1.0})
    assert given == f" π0 is the config's checkpoint `{can.policy.checkpoint}`, trained outside this folder."
