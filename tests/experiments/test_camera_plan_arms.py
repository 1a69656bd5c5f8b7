"""Camera-plan arms beside a run's columns: made in the run's folder, evaluated on its final cameras and
held-out scenes (paired with π0 and with a named column), found again by key."""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import yaml

from run_records import TINY, done_work

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "experiments" / "camera_plans"))

import camera_plans  # noqa: E402


def test_an_arm_is_paired_with_pi0_and_the_runs_column(tiny_run, tmp_path, monkeypatch):
    run_dir = tmp_path / "run"
    shutil.copytree(tiny_run[0], run_dir)
    config = tmp_path / "tiny.yaml"
    config.write_text(yaml.safe_dump(TINY))
    out = tmp_path / "arms.json"
    argv = ["camera_plans.py", "--config", str(config), "--out", str(run_dir), "--arm", "uniform:2x1",
            "--reference", "vantage", "--results", str(out)]  # fmt: skip
    monkeypatch.setattr(sys, "argv", argv)
    camera_plans.main()
    record = json.loads(out.read_text())
    arm = record["arms"]["uniform_2x1"]
    assert arm["plan"] == {"kind": "uniform", "demos": 2, "views_per_demo": 1, "seed": TINY.get("seed", 0)}
    base_views = record["base"]["views"]
    assert arm["final"]["views"]["trials"] == base_views["trials"] == 2  # 2 views × 1 rollout, as the run's
    assert arm["final"]["vs_base"]["views"]["clusters"] == 2  # paired scene for scene
    assert record["reference"] == "vantage" and arm["vs_reference"]["views"]["clusters"] == 2
    before = done_work(run_dir)
    # the folder's results.json now another seed's, this seed's kept beside it as a seeds script keeps it
    (run_dir / "results.json").rename(run_dir / f"results_seed{TINY.get('seed', 0)}.json")
    (run_dir / "results.json").write_text(json.dumps({"config": {"seed": 99}, "strategies": []}))
    camera_plans.main()  # again: every job found by key, the column found in the kept copy
    assert done_work(run_dir) == before
    assert json.loads(out.read_text())["arms"]["uniform_2x1"]["vs_reference"]["views"]["clusters"] == 2
    assert (
        sum(1 for kind, _ in before if kind == "finetune")
        == sum(1 for kind, _ in done_work(tiny_run[0]) if kind == "finetune") + 1
    )
