"""Keeping the default view: a run's column's fine-tune re-made under other fine-tune settings, in the run's
folder, paired with π0 and with the column's own fine-tune, found again by key."""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import pytest
import yaml

from run_records import TINY, done_work

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "experiments" / "default_view_kept"))

import default_view_kept  # noqa: E402


def a_copy_of_the_tiny_run(tiny_run, tmp_path: Path) -> tuple[Path, Path, Path]:
    """A copy of the tiny run's folder, its config file, and where the experiment's results go."""
    run_dir = tmp_path / "run"
    shutil.copytree(tiny_run[0], run_dir)
    config = tmp_path / "tiny.yaml"
    config.write_text(yaml.safe_dump(TINY))
    return run_dir, config, tmp_path / "kept.json"


@pytest.mark.e2e  # fine-tunes and evaluates twice (half a minute or more): make test-e2e and CI run it
def test_a_variant_is_the_columns_fine_tune_with_other_settings(tiny_run, tmp_path, monkeypatch):
    run_dir, config, out = a_copy_of_the_tiny_run(tiny_run, tmp_path)
    argv = ["default_view_kept.py", "--config", str(config), "--out", str(run_dir), "--column", "vantage",
            "--variant", "steps=2", "--variant", "steps=2,base_fraction=0.75", "--results", str(out)]  # fmt: skip
    monkeypatch.setattr(sys, "argv", argv)
    before = done_work(run_dir)
    default_view_kept.main()
    record = json.loads(out.read_text())
    chosen = tiny_run[1].strategies[0].best
    assert record["views"] == [list(v) for v in chosen.views]  # the column's own views
    assert set(record["variants"]) == {"steps=2", "steps=2,base_fraction=0.75"}
    for cell in record["variants"].values():
        assert cell["finetune"]["steps"] == 2
        assert cell["final"]["vs_base"]["views"]["clusters"] == 2  # paired with π0
        assert cell["vs_column"]["views"]["clusters"] == 2  # and with the column's fine-tune
    assert record["variants"]["steps=2,base_fraction=0.75"]["finetune"]["base_fraction"] == 0.75
    made = done_work(run_dir) - before
    assert sum(n for (kind, _), n in made.items() if kind == "finetune") == 2
    again = done_work(run_dir)
    default_view_kept.main()  # again: both fine-tunes and every evaluation found by key
    assert done_work(run_dir) == again
    monkeypatch.setattr(sys, "argv", [*argv[:6], "absent", *argv[7:]])
    with pytest.raises(SystemExit, match="holds no finished column 'absent'"):
        default_view_kept.main()


@pytest.mark.e2e  # renders a camera plan, fine-tunes and evaluates twice: make test-e2e and CI run it
def test_a_camera_plans_fine_tune_is_re_made_the_same_way(tiny_run, tmp_path, monkeypatch):
    run_dir, config, out = a_copy_of_the_tiny_run(tiny_run, tmp_path)
    argv = ["default_view_kept.py", "--config", str(config), "--out", str(run_dir), "--arm", "uniform:2x1",
            "--variant", "steps=2", "--results", str(out)]  # fmt: skip
    monkeypatch.setattr(sys, "argv", argv)
    before = done_work(run_dir)
    default_view_kept.main()
    record = json.loads(out.read_text())
    assert record["column"] == "uniform_2x1" and "views" not in record
    assert record["cameras"] == {"kind": "uniform", "demos": 2, "views_per_demo": 1, "seed": TINY.get("seed", 0)}
    (cell,) = record["variants"].values()
    assert cell["finetune"]["steps"] == 2 and cell["vs_column"]["views"]["clusters"] == 2
    assert (run_dir / cell["policy"] / "policy.json").is_file()  # the variant's fine-tune, named in the run
    made = done_work(run_dir) - before
    assert sum(n for (kind, _), n in made.items() if kind == "finetune") == 2  # the arm's own and the variant
    assert sum(n for (kind, _), n in made.items() if kind == "render") == 1  # one rendering, shared by both
    again = done_work(run_dir)
    default_view_kept.main()
    assert done_work(run_dir) == again
