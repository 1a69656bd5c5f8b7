"""Training data from a moving camera: each demo re-rendered with the camera on a path, its pose per step.

The camera of a :class:`~vantage.viewpoints.CameraPath` starts at the path's view and rotates by
(dv, dh) every control step, as it does in an evaluation: the frame of state t is drawn from the
path's pose after t steps. Each demo keeps those poses as ``obs/camera_pose`` (T, 7: position and
w-x-y-z quaternion, world frame, the evaluation's ``camera_pose`` observation) beside its frames, and
its first pose as its camera record (``vantage_camera``, with the field of view and image size), so
a camera-aware policy reads the pose of every frame it trains on. Rendering, keys, resume and scenery
work as :func:`vantage.data.render.render_dataset` does.
"""

from __future__ import annotations

import json
import os
from functools import partial
from pathlib import Path

import h5py
import numpy as np

from vantage import protocols
from vantage.cameras import CAMERA_KEY, CameraRecord, pose_vector
from vantage.data.camera_records import write_camera
from vantage.data.hdf5 import FORMAT_VERSION, open_dataset, write_images
from vantage.data.render import (
    DemoRenderer,
    RenderResult,
    check_render_settings,
    copy_subset,
    existing_render_key,
    record_render,
    render_spooled,
    source_demos,
)
from vantage.fileio import atomic_path, file_digest, json_digest, verified
from vantage.sim.meshes import DEFAULT_RENDER_PROFILE, check_profile
from vantage.sim.scenery import FIXED_SCENERY, Scenery
from vantage.viewpoints import CameraPath

PATH_ATTR = "vantage_camera_path"


def path_record(path: CameraPath) -> dict[str, object]:
    """A path as plain data: its step (dv, dh), its start view and its name."""
    return {"dv": path.dv, "dh": path.dh, "start": path.start.as_list(), "name": path.name}


def moving_render_key(source_digest: str, path: CameraPath, size: int, profile: str, demos: int | None,
                      scenery: Scenery) -> str:  # fmt: skip
    """Key of a moving-camera rendering: the source, the path, the image size and profile, the demos kept."""
    fields: dict[str, object] = {"source": source_digest, "path": path_record(path), "size": size,
                                 "format": FORMAT_VERSION, "profile": profile, "demos": demos,
                                 "protocol": protocols.version("render"), **scenery.record_fields()}  # fmt: skip
    return json_digest(fields, 24)


def _render_moving_demo(source: str, path: CameraPath, renderer: DemoRenderer, name: str) -> tuple[np.ndarray, dict]:
    """A demo's frames from the moving camera, its poses (T, 7) and its first camera's record (plain data)."""
    with h5py.File(source, "r") as f:
        group = f["data"][name]
        xml, states = str(group.attrs["model_file"]), group["states"][()]
    poses = path.poses(renderer.task.rig, len(states))
    record = renderer.place(xml, poses[0])
    frames = renderer.render(name, xml, states, poses=poses)
    vectors = np.stack([pose_vector(p.pos, p.quat_wxyz) for p in poses])
    return frames, {"poses": vectors, "record": record.as_dict()}


def render_moving(
    source: str | os.PathLike[str],
    path: CameraPath,
    out: str | os.PathLike[str],
    *,
    size: int = 84,
    profile: str = DEFAULT_RENDER_PROFILE,
    workers: int = 1,
    progress: bool = True,
    demos: int | None = None,
    scenery: Scenery = FIXED_SCENERY,
) -> RenderResult:
    """Write a copy of ``source`` (its first ``demos`` demos, if given) whose frames come from a camera moving
    along ``path``, each demo with its per-step poses (``obs/camera_pose``) and its first camera's record."""
    source, out = Path(source), Path(out)
    check_render_settings(size, workers)
    task, names, frame_count = source_demos(source, demos)
    check_profile(profile)
    key = moving_render_key(file_digest(source), path, size, profile, demos, scenery)
    if existing_render_key(out) == key and verified(out, unsealed_ok=lambda _path: True):
        return RenderResult(out, reused=True, demos=len(names), frames=frame_count)
    render_spooled(out, key, partial(_render_moving_demo, str(source), path), names,
                   partial(DemoRenderer, task, path.start, size, profile, scenery),
                   lambda rendered: _write_moving(source, out, names, rendered, path, key, size, profile, scenery),
                   workers=workers, desc=f"render along {path.label()}", progress=progress)  # fmt: skip
    return RenderResult(out, reused=False, demos=len(names), frames=frame_count)


def _write_moving(source: Path, out: Path, names: list[str], rendered: list[tuple[np.ndarray, dict]],
                  path: CameraPath, key: str, size: int, profile: str, scenery: Scenery) -> None:  # fmt: skip
    """``out``, atomically: the demos ``names`` of ``source`` with their moving camera's frames and poses."""
    with atomic_path(out) as tmp, open_dataset(source) as src, h5py.File(tmp, "w") as dst:
        copy_subset(src, dst, names)
        data = dst["data"]
        for name, (frames, camera) in zip(names, rendered, strict=True):
            group = data[name]
            obs = group.require_group("obs")
            write_images(obs, frames)
            if CAMERA_KEY in obs:
                del obs[CAMERA_KEY]
            obs.create_dataset(CAMERA_KEY, data=np.asarray(camera["poses"], dtype=np.float64))
            write_camera(group, CameraRecord.from_dict(camera["record"]))
            group.attrs.pop("vantage_view", None)  # no one view drew it
            group.attrs[PATH_ATTR] = path.label()
        data.attrs[PATH_ATTR] = json.dumps(path_record(path))
        data.attrs["vantage_views"] = json.dumps([])
        record_render(data, source, key, size, profile, scenery)
        dst.flush()
