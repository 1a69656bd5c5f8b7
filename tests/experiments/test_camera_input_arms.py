"""Camera-blind against camera-aware policies on the same data: each arm trained from scratch in the run's
folder, paired scene for scene, with its calibration sweep and randomized scenery; found again by key."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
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
    assert "vs_first_arm" not in record["arms"]["views1"]["none"]
    later = record["arms"]["uniform_2x1_randomized"]
    assert later["none"]["vs_first_arm"]["views"]["clusters"] == 2  # the plan arm's blind policy minus the first's
    assert "vs_first_arm" not in later["plucker"]
    (rendered,) = (tmp_path / "run").glob("data/*/cameras_*.hdf5")  # the plan arm's, in randomized scenery
    assert info(rendered).scenery == {"kind": "randomized", "seed": TINY.get("seed", 0)}
    before = done_work(tmp_path / "run")
    assert sum(1 for kind, _ in before if kind == "train") == 4
    camera_input.main()  # again: every policy and evaluation found by key
    assert done_work(tmp_path / "run") == before


def test_a_policy_told_the_default_camera_is_told_it_at_every_view(lift_view, tmp_path):
    """The diagnostic of whether a camera-aware policy acts on its map: its camera input held at the default
    camera's pose while the renderer draws the true view."""
    from vantage.cameras import CAMERA_KEY
    from vantage.evaluation import EvaluationProtocol, evaluate
    from vantage.sim.tasks import get_task
    from vantage.training import train
    from vantage.viewpoints import DEFAULT_VIEW, Viewpoint

    policy = train("bc", "tiny", [lift_view], tmp_path / "aware", overrides={"steps": 3, "camera": "plucker"},
                   progress=False)  # fmt: skip
    seen: list = []

    class Spied(camera_input.ToldDefaultCamera):
        def build(self, env):
            told = super().build(env)
            act_episodes = told.policy.act_episodes

            def noting(obs, episodes):
                seen.extend(obs[CAMERA_KEY])
                return act_episodes(obs, episodes)

            told.policy.act_episodes = noting
            return told

    result = evaluate(Spied(str(policy.path), task="Lift"), [Viewpoint(60, 20)],
                      EvaluationProtocol("Lift", rollouts=1, horizon=3, image_size=48), progress=False)  # fmt: skip
    assert result.cameras[0].trials == 1 and seen
    default = get_task("Lift").rig.pose_for(DEFAULT_VIEW)
    for pose in seen:  # the default camera's pose, though the renderer drew (60, 20)
        np.testing.assert_allclose(pose, [*default.pos, *default.quat_wxyz], atol=1e-6)
