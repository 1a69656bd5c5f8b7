"""Training data from a moving camera: each frame what the live camera on the path shows at that step, the
poses kept per step and read by a camera-aware policy's batches, exported and imported per frame."""

import json

import h5py
import numpy as np
import pytest

from vantage.cameras import CAMERA_KEY, pose_vector
from vantage.data.camera_records import camera_records, per_step_poses
from vantage.data.hdf5 import IMAGE_KEY, demo_names
from vantage.data.render_moving import render_moving
from vantage.errors import VantageError
from vantage.policies import get_family
from vantage.policies.batches import policy_spec
from vantage.policies.camera_input import dataset_camera_poses
from vantage.sim.env import ViewpointEnv
from vantage.sim.tasks import get_task
from vantage.training import policy_dataset
from vantage.viewpoints import CameraPath, Viewpoint

PATH = CameraPath(0.5, 1.0, start=Viewpoint(30, 0))  # large steps: the camera visibly moves within a demo


def _assert_as_live(live: np.ndarray, rendered: np.ndarray) -> None:
    difference = np.abs(live.astype(int) - rendered.astype(int))  # the saved model's 7th-digit rounding
    assert difference.max() <= 1 and (difference > 0).mean() < 0.002


@pytest.fixture(scope="module")
def moving(lift_raw, tmp_path_factory):
    return render_moving(lift_raw, PATH, tmp_path_factory.mktemp("moving") / "path.hdf5", size=48, progress=False)


def test_each_frame_is_what_the_moving_camera_shows_live_and_its_pose_is_kept(lift_raw, moving):
    assert not moving.reused
    with h5py.File(lift_raw) as f:
        seed = int(f["data/demo_0"].attrs["vantage_seed"])
        actions = f["data/demo_0/actions"][()]
    with h5py.File(moving.path) as f:
        group = f["data"]["demo_0"]
        frames, poses = group["obs"][IMAGE_KEY][()], group["obs"][CAMERA_KEY][()]
        assert "vantage_view" not in group.attrs and json.loads(f["data"].attrs["vantage_camera_path"])["dh"] == 1.0
    with ViewpointEnv("Lift", seed=0, camera=PATH, image_size=48) as env:
        obs = env.reset(seed=seed)
        live, live_poses = [obs[env.image_key]], [obs[CAMERA_KEY]]
        for action in actions[:5]:
            obs = env.step(action)[0]
            live.append(obs[env.image_key])
            live_poses.append(obs[CAMERA_KEY])
    for t in range(6):
        _assert_as_live(live[t], frames[t])
    assert np.allclose(poses[:6], np.array(live_poses), atol=1e-9)
    assert poses.shape == (len(actions), 7) and not np.allclose(poses[0], poses[-1])
    first = camera_records(moving.path)["demo_0"]  # the record: the first pose, the fov and size
    assert np.allclose(pose_vector(first.pose.pos, first.pose.quat_wxyz), poses[0]) and first.width == 48
    rig = get_task("Lift").rig
    expected = np.stack([pose_vector(p.pos, p.quat_wxyz) for p in PATH.poses(rig, len(actions))])
    assert np.allclose(poses, expected)


@pytest.mark.parametrize(("family", "way"), [("bc_rnn", "pose"), ("act", "plucker")])
def test_a_camera_aware_batch_carries_each_steps_pose(moving, family, way):
    """The real datasets of two families (a 10-step window; ACT's images to the current step only): every
    sample's pose at each step of its window is the moving camera's at that step, padded as robomimic pads."""
    poses, fovy = dataset_camera_poses(moving.path)
    assert fovy == 45.0 and poses["demo_0"].ndim == 2
    spec = policy_spec(moving.path, way)
    chosen = get_family(family)
    policy = chosen.policy_class(chosen.config("tiny", {"camera": way}), spec)
    dataset = policy_dataset(policy, [moving.path])
    inner = dataset.dataset
    for index in (0, 5, len(dataset) - 1):
        demo = inner._index_to_demo_id[index]
        at = index - inner._demo_id_to_start_indices[demo]
        got = dataset[index]["obs"][CAMERA_KEY]
        track = poses[demo]
        steps = np.clip(np.arange(at - (inner.n_frame_stack - 1), at - (inner.n_frame_stack - 1) + len(got)), 0,
                        len(track) - 1)  # fmt: skip
        assert np.array_equal(got, track[steps])
    assert len({tuple(p) for p in dataset[3]["obs"][CAMERA_KEY]}) > 1  # the pose changes inside a window


def test_found_again_by_key_and_bad_counts_refused(lift_raw, moving, tmp_path):
    assert render_moving(lift_raw, PATH, moving.path, size=48, progress=False).reused
    with pytest.raises(VantageError, match="has 3 demos, not 99: ask for at most 3"):
        render_moving(lift_raw, PATH, tmp_path / "x.hdf5", size=48, demos=99, progress=False)
    broken = tmp_path / "broken.hdf5"
    with h5py.File(moving.path) as src, h5py.File(broken, "w") as dst:
        for name in src:
            src.copy(src[name], dst, name=name)
        obs = dst["data"][demo_names(dst)[0]]["obs"]
        short = obs[CAMERA_KEY][:-1]
        del obs[CAMERA_KEY]
        obs.create_dataset(CAMERA_KEY, data=short)
    with pytest.raises(VantageError, match="obs/camera_pose has shape"):
        per_step_poses(broken)
