"""A camera-aware policy started from a camera-blind π0: it acts exactly as π0 until a fine-tune teaches it
the camera, for every family that takes the ray map; a fine-tune with ``camera: plucker`` writes a
camera-aware checkpoint under a key of its own, and what cannot widen is refused in one line."""

import h5py
import numpy as np
import pytest
import torch

from vantage.cameras import CAMERA_KEY
from vantage.errors import VantageError
from vantage.policies import family_names, get_family
from vantage.policies.batches import spec_of_dataset
from vantage.sim.tasks import get_task
from vantage.training import load_policy, train
from vantage.training.camera_start import camera_aware_start, widened_state
from vantage.training.finetune import finetune
from vantage.viewpoints import Viewpoint

RAY_FAMILIES = [n for n in family_names() if "plucker" in get_family(n).policy_class.camera_inputs]


def observations(dataset, steps: int = 3) -> list[dict[str, np.ndarray]]:
    with h5py.File(dataset) as f:
        obs = f["data/demo_0/obs"]
        return [{k: obs[k][t] for k in obs if k != CAMERA_KEY} for t in range(steps)]


def episode(policy, steps: list[dict[str, np.ndarray]]) -> list[np.ndarray]:
    torch.manual_seed(0)  # sampling heads and diffusion draw their noise from torch
    policy.reset()
    return [policy.act(obs) for obs in steps]


@pytest.mark.parametrize("name", RAY_FAMILIES)
def test_the_widened_policy_acts_as_the_blind_one_at_any_camera(name, lift_default):
    family = get_family(name)
    torch.manual_seed(1)
    blind = family.policy_class(family.config("tiny"), spec_of_dataset(lift_default))
    aware = camera_aware_start(blind, "plucker", lift_default)
    assert aware.spec.camera == "plucker" and aware.config.camera == "plucker" and blind.spec.camera == "none"
    steps = observations(lift_default)
    expected = episode(blind, steps)
    for view in (Viewpoint(0, 0), Viewpoint(-60, 25)):
        pose = get_task("Lift").rig.pose_for(view)
        told = [{**obs, CAMERA_KEY: np.array([*pose.pos, *pose.quat_wxyz], dtype=np.float32)} for obs in steps]
        for got, want in zip(episode(aware, told), expected, strict=True):
            np.testing.assert_allclose(got, want, atol=1e-5)


def test_only_input_channels_widen_and_only_with_zeros():
    blind = {"conv": torch.ones(4, 3, 2, 2), "bias": torch.ones(4)}
    aware = widened_state(blind, {"conv": torch.randn(4, 9, 2, 2), "bias": torch.randn(4)})
    assert torch.equal(aware["conv"][:, :3], blind["conv"]) and not aware["conv"][:, 3:].any()
    assert torch.equal(aware["bias"], blind["bias"])
    with pytest.raises(VantageError, match=r"shape \(4, 3, 2, 2\) cannot widen to \(5, 9, 2, 2\)"):
        widened_state(blind, {"conv": torch.zeros(5, 9, 2, 2), "bias": torch.zeros(4)})
    with pytest.raises(VantageError, match="not the blind one's"):
        widened_state(blind, {"conv": torch.zeros(4, 9, 2, 2), "bias": torch.zeros(4), "pose": torch.zeros(2)})


def test_a_camera_aware_fine_tune_of_a_blind_pi0(lift_default, lift_view, tmp_path):
    pi0 = train("bc", "tiny", [lift_default], tmp_path / "pi0", overrides={"steps": 3}, progress=False)
    blind = finetune(pi0.path, [lift_default, lift_view], tmp_path / "blind", overrides={"steps": 3}, progress=False)
    aware = finetune(pi0.path, [lift_default, lift_view], tmp_path / "aware",
                     overrides={"steps": 3, "camera": "plucker"}, progress=False)  # fmt: skip
    assert aware.key != blind.key and aware.meta["finetune"]["camera"] == "plucker"
    assert aware.meta["spec"]["camera"] == "plucker" and aware.meta["config"]["camera"] == "plucker"
    assert "camera" not in blind.meta["spec"] and blind.meta["finetune"]["camera"] == "none"
    assert aware.meta["d0_loss"]["base"] == pytest.approx(blind.meta["d0_loss"]["base"], rel=1e-5)  # π0's loss
    policy, _ = load_policy(aware.path)
    assert policy.spec.camera == "plucker"  # a checkpoint that evaluates as camera-aware
    steps = observations(lift_view, steps=1)
    poses = [get_task("Lift").rig.pose_for(Viewpoint(h, v)) for h, v in ((0, 0), (-60, 25))]
    acts = [episode(policy, [{**steps[0], CAMERA_KEY: np.array([*p.pos, *p.quat_wxyz], dtype=np.float32)}])[0]
            for p in poses]  # fmt: skip
    assert not np.array_equal(*acts)  # the ray map's weights left zero: the fine-tune taught it the camera
    with pytest.raises(VantageError, match="optimizer_state is fresh"):
        finetune(pi0.path, [lift_default, lift_view], tmp_path / "base",
                 overrides={"steps": 3, "camera": "plucker", "optimizer_state": "base"}, progress=False)  # fmt: skip
    with pytest.raises(VantageError, match="already takes the camera"):
        camera_aware_start(policy, "plucker", lift_default)
