"""Which camera drew each demo of a dataset: its :class:`~vantage.cameras.CameraRecord`.

A file rendered with a camera per demonstration (:func:`vantage.data.render.render_with_cameras`) stores
each demo's record as JSON in the demo's ``vantage_camera`` attribute. A file rendered from one view of
Θ (``vantage render --view``, every run's D0 and Dθ) keeps the bytes it always had, so every key made
from it stands: its record is derived on reading from the demo's ``vantage_view`` through the task's
camera rig, the field of view of the camera in the demo's saved model and the image size. An imported
robomimic file rendered by robosuite is the task's default camera. A demo with none of these (a real
robot's recording without a calibration) has no record.
"""

from __future__ import annotations

import functools
import json
import os
import xml.etree.ElementTree as ET
from typing import Any

import h5py
import numpy as np

from vantage.cameras import CAMERA_KEY, CameraRecord
from vantage.data.hdf5 import IMAGE_KEY, demo_names, env_args, open_dataset
from vantage.errors import VantageError
from vantage.viewpoints import DEFAULT_VIEW, Viewpoint

CAMERA_ATTR = "vantage_camera"
#: MuJoCo's field of view for a camera whose MJCF element gives none
MUJOCO_DEFAULT_FOVY = 45.0


def write_camera(group: h5py.Group, record: CameraRecord) -> None:
    """Store ``record`` as the demo's camera (JSON in its ``vantage_camera`` attribute)."""
    group.attrs[CAMERA_ATTR] = json.dumps(record.as_dict())


def stored_camera(group: h5py.Group, where: str) -> CameraRecord | None:
    """The demo's stored camera record, None if it has none; a damaged one is one line naming the demo."""
    raw = group.attrs.get(CAMERA_ATTR)
    if raw is None:
        return None
    try:
        fields: Any = json.loads(raw)
    except (TypeError, ValueError):
        raise VantageError(f"{where}: its {CAMERA_ATTR} is not JSON: render the file again") from None
    if not isinstance(fields, dict):
        raise VantageError(f"{where}: its {CAMERA_ATTR} is not a camera record: render the file again")
    try:
        return CameraRecord.from_dict(fields)
    except VantageError as exc:
        raise VantageError(f"{where}: {exc}") from None


@functools.lru_cache(maxsize=8)
def model_fovy(xml: str, camera: str) -> float | None:
    """The vertical field of view of ``camera`` in a saved MJCF model, or None if the model has no such camera.

    Kept for the last few models: the demos one environment recorded share one XML, parsed once per file."""
    try:
        root = ET.fromstring(xml)
    except ET.ParseError:
        return None
    for element in root.iter("camera"):
        if element.get("name") == camera:
            return float(element.get("fovy", MUJOCO_DEFAULT_FOVY))
    return None


def derived_camera(group: h5py.Group, task: str) -> CameraRecord | None:
    """The camera of a demo rendered from a view of Θ (or by robosuite at the default camera), from its
    view, the task's rig, its saved model's field of view and its image size; None where that is unknown."""
    from vantage.sim.tasks import TASKS

    spec = TASKS.get(task)
    xml = group.attrs.get("model_file")
    obs = group.get("obs", {})
    if spec is None or xml is None or IMAGE_KEY not in obs:
        return None
    fovy = model_fovy(str(xml), spec.camera)
    if fovy is None:
        return None
    view = group.attrs.get("vantage_view")
    viewpoint = DEFAULT_VIEW if view is None else Viewpoint(float(view[0]), float(view[1]))
    height, width = (int(n) for n in obs[IMAGE_KEY].shape[1:3])
    return CameraRecord(spec.rig.pose_for(viewpoint), fovy, width, height)


def demo_camera(f: h5py.File, name: str, path: str | os.PathLike[str] = "") -> CameraRecord | None:
    """Demo ``name``'s camera: the stored record, else the derived one, else None."""
    group = f["data"][name]
    stored = stored_camera(group, f"{path}: data/{name}" if path else f"data/{name}")
    return stored if stored is not None else derived_camera(group, env_args(f)["env_name"])


def cameras_in(f: h5py.File, path: str | os.PathLike[str] = "") -> dict[str, CameraRecord | None]:
    """Every demo's camera in an open file, by demo name (None where a demo's camera is not known)."""
    return {name: demo_camera(f, name, path) for name in demo_names(f)}


def camera_records(path: str | os.PathLike[str]) -> dict[str, CameraRecord | None]:
    """Every demo's camera, by demo name (None where a demo's camera is not known)."""
    with open_dataset(path) as f:
        return cameras_in(f, path)


def poses_in(f: h5py.File, path: str | os.PathLike[str] = "") -> dict[str, np.ndarray]:
    """The per-step camera poses (T, 7) of an open file's demos drawn by a moving camera (``obs/camera_pose``),
    by name; one whose poses do not fit its frames is one line."""
    out = {}
    for name in demo_names(f):
        obs = f["data"][name].get("obs", {})
        if CAMERA_KEY not in obs:
            continue
        poses = np.asarray(obs[CAMERA_KEY][()], dtype=np.float64)
        steps = f["data"][name]["actions"].shape[0]
        if poses.shape != (steps, 7) or not np.all(np.isfinite(poses)):
            raise VantageError(f"{path}: data/{name}: obs/{CAMERA_KEY} has shape {poses.shape} for {steps} "
                               "steps (or is not finite): render the file again")  # fmt: skip
        out[name] = poses
    return out


def per_step_poses(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """The per-step camera poses (T, 7) of the demos drawn by a moving camera, by name (:func:`poses_in`)."""
    with open_dataset(path) as f:
        return poses_in(f, path)


def attach_camera(path: str | os.PathLike[str], record: CameraRecord) -> int:
    """Give every demo of ``path`` the camera ``record`` (a calibrated rig's), atomically; the number of
    demos. Frames of another size than the record's are refused in one line."""
    import shutil

    from vantage.fileio import atomic_path

    with atomic_path(path) as tmp:
        shutil.copyfile(path, tmp)
        with h5py.File(tmp, "a") as f:
            names = demo_names(f)
            for name in names:
                obs = f["data"][name].get("obs", {})
                if IMAGE_KEY in obs:
                    height, width = (int(n) for n in obs[IMAGE_KEY].shape[1:3])
                    if (width, height) != (record.width, record.height):
                        raise VantageError(
                            f"{path}: data/{name} has {width}x{height} frames, the camera record "
                            f"{record.width}x{record.height}: calibrate from an image of the size you import"
                        )
                write_camera(f["data"][name], record)
    return len(names)


def plan_in(f: h5py.File) -> dict[str, Any] | None:
    """The camera plan that drew an open file's cameras (``vantage render --cameras``), or None."""
    plan = f["data"].attrs.get("vantage_camera_plan")
    return None if plan is None else json.loads(plan)


def camera_plan_of(path: str | os.PathLike[str]) -> dict[str, Any] | None:
    """The camera plan that drew a file's cameras (``vantage render --cameras``), or None."""
    with open_dataset(path) as f:
        return plan_in(f)


def require_cameras(path: str | os.PathLike[str]) -> dict[str, CameraRecord]:
    """Every demo's camera, for a policy that takes the camera as input; a demo without one is one line."""
    records = camera_records(path)
    missing = [name for name, record in records.items() if record is None]
    if missing:
        raise VantageError(
            f"{path}: {len(missing)} of {len(records)} demos have no camera record (first: {missing[0]}): a "
            "camera-aware policy needs them; render the file with Vantage, or attach a calibrated camera"
        )
    return {name: record for name, record in records.items() if record is not None}
