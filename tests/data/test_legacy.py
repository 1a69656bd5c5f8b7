"""Import of robomimic datasets recorded with robosuite ≤ 1.4 (old per-arm controller_configs)."""

import json

import h5py
import numpy as np

from vantage.data.hdf5 import IMAGE_KEY, env_args
from vantage.data.legacy import convert_env_args, import_dataset, is_legacy
from vantage.data.render import render_dataset
from vantage.viewpoints import Viewpoint

# env_args as robomimic 0.3 wrote them for robosuite 1.4 (its v141 image datasets)
OLD_CONTROLLER = {
    "type": "OSC_POSE",
    "input_max": 1,
    "input_min": -1,
    "output_max": [0.05, 0.05, 0.05, 0.5, 0.5, 0.5],
    "output_min": [-0.05, -0.05, -0.05, -0.5, -0.5, -0.5],
    "kp": 150,
    "damping": 1,
    "impedance_mode": "fixed",
    "kp_limits": [0, 300],
    "damping_limits": [0, 10],
    "position_limits": None,
    "orientation_limits": None,
    "uncouple_pos_ori": True,
    "control_delta": True,
    "interpolation": None,
    "ramp_ratio": 0.2,
}
OLD_ENV_ARGS = {
    "env_name": "Lift",
    "type": 1,
    "env_kwargs": {
        "has_renderer": False,
        "has_offscreen_renderer": True,
        "ignore_done": True,
        "use_object_obs": True,
        "use_camera_obs": False,
        "control_freq": 20,
        "controller_configs": OLD_CONTROLLER,
        "robots": ["Panda"],
        "camera_depths": False,
        "camera_heights": 84,
        "camera_widths": 84,
        "reward_shaping": False,
        "render_gpu_device_id": 0,
    },
}


def test_old_controller_config_becomes_a_composite_one():
    assert is_legacy(OLD_ENV_ARGS)
    new = convert_env_args(OLD_ENV_ARGS)
    assert not is_legacy(new)
    controller = new["env_kwargs"]["controller_configs"]
    assert controller["type"] == "BASIC"
    arm = controller["body_parts"]["right"]
    assert arm["type"] == "OSC_POSE" and arm["kp"] == 150 and arm["gripper"] == {"type": "GRIP"}
    assert "render_gpu_device_id" not in new["env_kwargs"]
    assert OLD_ENV_ARGS["env_kwargs"]["controller_configs"]["type"] == "OSC_POSE"  # input untouched


def test_an_old_dataset_imports_and_re_renders(lift_raw, tmp_path):
    old = tmp_path / "old.hdf5"
    with h5py.File(lift_raw) as src, h5py.File(old, "w") as dst:
        src.copy(src["data"], dst, name="data")  # an old file: no masks, no vantage attributes
        for key in [k for k in dst["data"].attrs if k.startswith("vantage_")]:
            del dst["data"].attrs[key]
        dst["data"].attrs["env_args"] = json.dumps(OLD_ENV_ARGS)
    imported, converted = import_dataset(old, tmp_path / "imported.hdf5")
    assert converted
    with h5py.File(imported) as f:
        assert not is_legacy(env_args(f))
        assert len(f["mask/train"]) == 3
    rendered = render_dataset(imported, Viewpoint(-45, 0), tmp_path / "r.hdf5", size=32, progress=False).path
    with h5py.File(rendered) as f:
        assert f["data/demo_0/obs"][IMAGE_KEY].shape[1:] == (32, 32, 3)
        assert np.asarray(f["data/demo_0/obs"][IMAGE_KEY]).std() > 5


def test_a_current_dataset_imports_unchanged(lift_raw, tmp_path):
    imported, converted = import_dataset(lift_raw, tmp_path / "same.hdf5")
    assert not converted
    with h5py.File(imported) as a, h5py.File(lift_raw) as b:
        assert env_args(a) == env_args(b)
