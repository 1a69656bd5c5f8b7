"""A policy shown one frozen frame in place of its camera's image: what it gets from the robot's state alone."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml

from run_records import TINY

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "experiments" / "frozen_image"))

import frozen_image  # noqa: E402


@pytest.fixture(scope="module")
def tiny_bc(lift_default, tmp_path_factory) -> Path:
    from vantage.training import train

    out = tmp_path_factory.mktemp("frozen") / "bc"
    return train("bc", "tiny", [lift_default], out, overrides={"steps": 3}, progress=False).path


def test_the_frozen_policy_sees_the_first_frame_of_d0_at_every_step_and_the_true_state(tiny_bc, lift_default):
    from vantage.evaluation import EvaluationProtocol, evaluate
    from vantage.viewpoints import Viewpoint

    seen: dict[str, list] = {"image": [], "state": []}

    class Spied(frozen_image.FrozenImagePolicy):
        def build(self, env):
            frozen = super().build(env)
            act_episodes = frozen.policy.act_episodes

            def noting(obs, episodes):
                seen["image"].extend(obs["agentview_image"])
                seen["state"].extend(obs["robot0_eef_pos"])
                return act_episodes(obs, episodes)

            frozen.policy.act_episodes = noting
            return frozen

    protocol = EvaluationProtocol("Lift", rollouts=1, horizon=4, image_size=48)
    evaluate(Spied(str(tiny_bc), data=str(lift_default)), [Viewpoint(60, 20)], protocol, progress=False)
    with h5py.File(lift_default, "r") as f:
        first = np.asarray(f["data/demo_0/obs/agentview_image"][0])
    assert len(seen["image"]) == 4
    for image in seen["image"]:  # D0's first frame, though the renderer drew (60, 20)
        np.testing.assert_array_equal(image, first)
    assert not np.allclose(seen["state"][0], seen["state"][-1])  # the state is the robot's own, moving


def test_the_script_pairs_frozen_with_as_is_on_the_same_scenes_and_keeps_both_by_key(
    tiny_bc, lift_default, tmp_path, monkeypatch
):
    config = tmp_path / "tiny.yaml"
    config.write_text(yaml.safe_dump({**TINY, "image_size": 48}))
    out = tmp_path / "results.json"
    argv = ["frozen_image.py", "--config", str(config), "--checkpoint", str(tiny_bc), "--data", str(lift_default),
            "--out", str(tmp_path / "evals"), "--json", str(out)]  # fmt: skip
    monkeypatch.setattr(sys, "argv", argv)
    frozen_image.main()
    (row,) = json.loads(out.read_text())["checkpoints"]
    assert row["as_is"]["trials"] == row["frozen"]["trials"] == 2  # TINY's two views × one rollout
    assert row["frozen_minus_as_is"]["clusters"] == 2  # paired (camera, rollout) by (camera, rollout)
    assert len(list((tmp_path / "evals").glob("*.json"))) == 2

    def no_evaluation(*args, **kwargs):
        raise AssertionError("evaluated again")

    monkeypatch.setattr(frozen_image, "evaluate", no_evaluation)
    frozen_image.main()  # both found by key
    assert json.loads(out.read_text())["checkpoints"] == [row]
