"""Camera-blind against camera-aware policies on the same data: each arm trained from scratch in the run's
folder, paired scene for scene, with its calibration sweep and randomized scenery; found again by key."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
import yaml

from run_records import TINY, done_work

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "experiments" / "camera_input"))

import camera_input  # noqa: E402
from vantage.data.hdf5 import info  # noqa: E402


@pytest.mark.e2e  # trains four tiny policies (half a minute or more): make test-e2e and CI run it
def test_blind_and_aware_policies_on_each_arm(tmp_path, monkeypatch):
    config = tmp_path / "tiny.yaml"
    config.write_text(yaml.safe_dump(TINY))
    out = tmp_path / "arms.json"
    argv = ["camera_input.py", "--config", str(config), "--out", str(tmp_path / "run"), "--arm", "views:45,15",
            "--arm", "uniform:2x1@randomized", "--camera", "none", "--camera", "plucker", "--noise-deg", "5",
            "--randomized-scenery", "--results", str(out)]  # fmt: skip
    monkeypatch.setattr(sys, "argv", argv)
    camera_input.main()
    record = json.loads(out.read_text())
    assert set(record["arms"]) == {"views1", "uniform_2x1_randomized"}
    for cells in record["arms"].values():
        assert set(cells) == {"none", "plucker"}
        assert cells["plucker"]["final"]["vs_base"]["views"]["clusters"] == 2  # paired with the blind one
        assert cells["none"]["final"]["vs_base"] is None
        assert cells["plucker"]["noise"]["5"]["trials"] == 2
        assert cells["none"]["randomized_scenery"]["trials"] == 2
    (rendered,) = (tmp_path / "run").glob("data/*/cameras_*.hdf5")  # the plan arm's, in randomized scenery
    assert info(rendered).scenery == {"kind": "randomized", "seed": TINY.get("seed", 0)}
    before = done_work(tmp_path / "run")
    assert sum(1 for kind, _ in before if kind == "train") == 4
    camera_input.main()  # again: every policy and evaluation found by key
    assert done_work(tmp_path / "run") == before
