"""A camera-aware policy through `vantage run`: π0 and its fine-tunes read each demo's camera, and the
run's evaluations tell them the camera they are drawn from."""

from __future__ import annotations

import copy

import pytest

from run_records import TINY
from vantage.pipeline.config import config_from_dict
from vantage.pipeline.run import run_pipeline
from vantage.training import read_checkpoint


@pytest.mark.e2e  # a whole tiny run (a minute or so): make test-e2e and CI run it
def test_a_run_with_a_camera_aware_act(tmp_path) -> None:
    config = copy.deepcopy(TINY)
    config["policy"] = {"family": "act", "preset": "tiny", "steps": 4, "overrides": {"camera": "plucker"}}
    results = run_pipeline(config_from_dict(config), tmp_path / "run", progress=False)
    pi0 = read_checkpoint(tmp_path / "run" / results.base.policy)
    assert pi0.meta["spec"]["camera"] == "plucker" and pi0.meta["config"]["camera"] == "plucker"
    (vantage,) = results.strategies
    tuned = read_checkpoint(tmp_path / "run" / vantage.best.policy)
    assert tuned.meta["spec"]["camera"] == "plucker"  # a fine-tune keeps π0's inputs
    assert results.base.final.views.trials == 2 and vantage.final.dynamic.trials == 6


@pytest.mark.e2e  # a whole tiny run (a minute or so): make test-e2e and CI run it
def test_a_runs_fine_tunes_made_camera_aware_from_a_blind_pi0(tmp_path) -> None:
    config = {**copy.deepcopy(TINY), "finetune": {"steps": 3, "camera": "plucker"}}
    results = run_pipeline(config_from_dict(config), tmp_path / "run", progress=False)
    pi0 = read_checkpoint(tmp_path / "run" / results.base.policy)
    assert "camera" not in pi0.meta["spec"]  # π0 stays camera-blind, with the key it always had
    (vantage,) = results.strategies
    tuned = read_checkpoint(tmp_path / "run" / vantage.best.policy)
    assert tuned.meta["spec"]["camera"] == "plucker" and tuned.meta["finetune"]["camera"] == "plucker"
    assert vantage.final.views.trials == 2 and vantage.final.dynamic.trials == 6  # evaluated as camera-aware
