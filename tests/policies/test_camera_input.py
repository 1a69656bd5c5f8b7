"""The camera as policy input: the torch ray map is the reference one, the batches carry each demo's pose,
the action follows the camera alone, evaluation tells the policy the pose the rig believes, and the
families that do not take it, or files without camera records, are refused in one line."""

import h5py
import numpy as np
import pytest
import torch

from vantage.cameras import CAMERA_KEY, CameraRecord, plucker_map
from vantage.data.camera_records import camera_records
from vantage.errors import VantageError
from vantage.evaluation import CheckpointPolicy, EvaluationProtocol, evaluate
from vantage.evaluation.scenes import PlacementNoise
from vantage.policies import family_names, get_family
from vantage.policies.batches import batch_loader, policy_spec
from vantage.policies.camera_input import plucker_rays
from vantage.sim.tasks import get_task
from vantage.training import policy_dataset, train
from vantage.training.finetune import finetune
from vantage.viewpoints import CameraPose, Viewpoint

#: (family, way) for every way each registered family takes the camera
CAMERA_CASES = [(n, way) for n in family_names() for way in sorted(get_family(n).policy_class.camera_inputs)]
BUILT_IN = {"bc", "bc_rnn", "bcq", "bc_transformer", "act", "diffusion"}


def test_the_torch_ray_map_is_the_reference_one():
    rig = get_task("Lift").rig
    poses = [rig.pose_for(Viewpoint(h, v)) for h, v in ((0, 0), (-60, 25), (85, -40))]
    vectors = torch.tensor([[*p.pos, *p.quat_wxyz] for p in poses])
    maps = plucker_rays(vectors, 45.0, 12, 20)
    for pose, got in zip(poses, maps, strict=True):
        expected = plucker_map(CameraRecord(pose, 45.0, 20, 12))
        assert got.shape == (6, 12, 20)
        np.testing.assert_allclose(got.numpy(), expected, atol=1e-5)


def test_every_built_in_family_takes_the_camera():
    ways = {n: get_family(n).policy_class.camera_inputs for n in BUILT_IN}
    assert ways["act"] == ways["diffusion"] == {"plucker"}
    assert all(ways[n] == {"plucker", "pose"} for n in BUILT_IN - {"act", "diffusion"})


def build(name, spec, camera="plucker"):
    family = get_family(name)
    return family.policy_class(family.config("tiny", {"camera": camera}), spec)


@pytest.mark.parametrize(("name", "way"), CAMERA_CASES)
def test_batches_carry_each_demos_camera_and_the_action_follows_it(name, way, lift_view):
    spec = policy_spec(lift_view, way)
    assert spec.camera == way and spec.camera_fovy == 45.0 and CAMERA_KEY in spec.obs_keys
    policy = build(name, spec, way)
    batch = next(iter(batch_loader(policy_dataset(policy, [lift_view]), 4, seed=0)))
    record = next(iter(camera_records(lift_view).values()))
    expected = torch.tensor([*record.pose.pos, *record.pose.quat_wxyz])
    assert torch.allclose(batch["obs"][CAMERA_KEY], expected.expand_as(batch["obs"][CAMERA_KEY]))
    assert np.isfinite(policy.train_step(batch))
    with h5py.File(lift_view) as f:
        obs = {k: f["data/demo_0/obs"][k][0] for k in spec.file_keys}
    moved = get_task("Lift").rig.pose_for(Viewpoint(-40, -20))

    def action(pose: CameraPose) -> np.ndarray:
        torch.manual_seed(0)
        policy.reset()
        return policy.act({**obs, CAMERA_KEY: np.array([*pose.pos, *pose.quat_wxyz], dtype=np.float32)})

    assert np.array_equal(action(record.pose), action(record.pose))
    assert not np.allclose(action(record.pose), action(moved))  # the same pixels, another camera


def test_the_camera_blind_setting_writes_the_spec_and_keys_it_always_had(lift_view):
    blind = policy_spec(lift_view)
    assert "camera" not in blind.as_dict() and CAMERA_KEY not in blind.obs_keys
    family = get_family("act")
    from vantage.policies.base import key_values

    assert "camera" not in key_values(family.config("cpu"))
    assert key_values(family.config("cpu", {"camera": "plucker"}))["camera"] == "plucker"


def test_families_without_camera_input_and_files_without_records_are_refused(lift_view, tmp_path):
    spec = policy_spec(lift_view, "pose")
    with pytest.raises(VantageError, match="'pose' is not built for this family: use camera: none or plucker") as err:
        build("act", spec, "pose")
    assert "\n" not in str(err.value)
    unknown = tmp_path / "no_records.hdf5"
    unknown.write_bytes(lift_view.read_bytes())
    with h5py.File(unknown, "a") as f:
        del f["data/demo_0"].attrs["model_file"]  # nothing left to tell which camera drew it
    with pytest.raises(VantageError, match="no camera record") as err:
        policy_spec(unknown, "plucker")
    assert "\n" not in str(err.value)


def test_robomimic_crops_the_image_and_its_ray_map_together(lift_view):
    """A camera-aware BC's crop randomizer takes one window for all 9 channels, in training and at eval."""
    policy = build("bc", policy_spec(lift_view, "plucker"))
    (crop,) = [m for m in policy.algo.nets.modules() if type(m).__name__ == "AnyChannelCropRandomizer"]
    size = policy.spec.image_size
    ramp = torch.arange(size * size, dtype=torch.float32).reshape(1, 1, size, size)
    x = ramp.expand(2, 9, size, size).clone()
    x[:, 3:] += 0.5  # the map's channels: the same pixel index, told apart from the image's
    crop.train()
    out = crop.forward_in(x)
    assert out.shape[-3:] == (9, policy.config.crop, policy.config.crop)
    assert torch.equal(out[:, 3:] - 0.5, out[:, :1].expand_as(out[:, 3:]))  # every channel: the same window
    assert torch.equal(out[:, :3], out[:, :1].expand_as(out[:, :3]))
    crop.eval()
    centre = crop.forward_in(x)
    top = (size - policy.config.crop) // 2
    assert torch.equal(centre, x[..., top : top + policy.config.crop, top : top + policy.config.crop])


@pytest.mark.parametrize("name", ["act", "bc"])
def test_a_camera_aware_checkpoint_fine_tunes_and_is_told_the_believed_camera(name, lift_default, lift_view, tmp_path):
    pi0 = train(name, "tiny", [lift_default], tmp_path / "pi0", overrides={"steps": 3, "camera": "plucker"},
                progress=False)  # fmt: skip
    assert pi0.meta["spec"]["camera"] == "plucker"
    tuned = finetune(pi0.path, [lift_default, lift_view], tmp_path / "ft", overrides={"steps": 3}, progress=False)
    seen: list[np.ndarray] = []

    class Spied(CheckpointPolicy):
        """The checkpoint, noting every camera pose it is told."""

        def build(self, env):
            policy = super().build(env)
            act_episodes = policy.act_episodes

            def noting(obs, episodes):
                seen.extend(obs[CAMERA_KEY])
                return act_episodes(obs, episodes)

            policy.act_episodes = noting
            return policy

    result = evaluate(
        Spied(str(tuned.path)),
        [Viewpoint(30, 15)],
        EvaluationProtocol("Lift", rollouts=1, horizon=3, image_size=48, noise=PlacementNoise(5.0)),
        progress=False,
    )
    assert result.cameras[0].trials == 1 and seen and result.rollouts[0]["executed"] != [30.0, 15.0]
    believed = get_task("Lift").rig.pose_for(Viewpoint(30, 15))
    for pose in seen:  # the nominal view's pose, though the renderer drew the camera 5° off it
        np.testing.assert_allclose(pose, [*believed.pos, *believed.quat_wxyz], atol=1e-6)
