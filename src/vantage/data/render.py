"""Re-render a dataset's image observations from viewpoint θ (robomimic's ``dataset_states_to_obs``).

Demonstrations are recorded once as simulator states; the camera images a policy trains on are
rendered afterwards from any camera. Each demo's model is rebuilt from its saved XML first (Lift
draws its cube size into the model, not the state), then every state is restored and drawn.
Rendering is a pure function of (model XML, state, view, size), so the result is identical for
any number of workers, and a repeated call with the same inputs finds the file it wrote before.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import h5py
import mujoco
import numpy as np

from vantage import protocols
from vantage.cameras import CameraRecord
from vantage.data.camera_plans import CameraPlan, Placement, draw_cameras
from vantage.data.camera_records import write_camera
from vantage.data.hdf5 import (
    FORMAT_VERSION,
    demo_names,
    env_args,
    open_dataset,
    read_mask,
    validate,
    write_images,
    write_masks,
)
from vantage.errors import SettingError, VantageError
from vantage.execution import map_ordered
from vantage.fileio import atomic_path, file_digest, json_digest, seal, verified
from vantage.sim.meshes import DEFAULT_RENDER_PROFILE, ROBOSUITE_PROFILE, check_profile
from vantage.sim.render import FastRenderer
from vantage.sim.scenery import FIXED_SCENERY, Scenery
from vantage.sim.tasks import get_task
from vantage.spool import spooled
from vantage.viewpoints import CameraPose, Viewpoint


@dataclass(frozen=True)
class RenderResult:
    path: Path
    reused: bool
    demos: int
    frames: int


def render_key(source_digest: str, view: Viewpoint, size: int, profile: str, demos: int | None = None,
               scenery: Scenery = FIXED_SCENERY) -> str:  # fmt: skip
    fields: dict[str, object] = {"source": source_digest, "view": view.as_list(), "size": size}
    fields["format"] = FORMAT_VERSION
    if profile != ROBOSUITE_PROFILE:  # files rendered before profiles existed keep their keys
        fields["profile"] = profile
    if demos is not None:  # a subset: the first ``demos`` demos only
        fields["demos"] = demos
    fields.update(scenery.record_fields())  # fixed-scenery files keep their keys
    if protocols.key_parts("render"):
        fields["protocol"] = protocols.version("render")
    return json_digest(fields, 24, sort_keys=False)  # insertion order: the keys of files rendered so far


def existing_render_key(path: Path) -> str | None:
    try:
        with h5py.File(path, "r") as f:
            return str(f["data"].attrs.get("vantage_render_key", "")) or None
    except (OSError, KeyError):
        return None


def _copy_metadata(src: h5py.File, dst: h5py.File) -> h5py.Group:
    """Everything of ``src`` but its demos and masks: the top-level groups and the data group's attributes;
    the new, empty data group."""
    for name in src:
        if name not in ("data", "mask"):
            src.copy(src[name], dst, name=name)
    data = dst.create_group("data")
    for key, value in src["data"].attrs.items():
        data.attrs[key] = value
    return data


def copy_subset(src: h5py.File, dst: h5py.File, names: list[str]) -> None:
    """The file's metadata and the demos ``names`` only, with their masks and step total."""
    data = _copy_metadata(src, dst)
    for name in names:
        src.copy(src["data"][name], data, name=name)
    data.attrs["total"] = int(sum(data[n]["actions"].shape[0] for n in names))
    data.attrs["vantage_demos_kept"] = len(names)
    if "mask" in src:
        kept = set(names)
        write_masks(dst, {m: [d for d in read_mask(src, m) if d in kept] for m in ("train", "valid")})


def load_saved_model(xml: str) -> mujoco.MjModel:
    """A demo's saved MJCF model, with asset paths rewritten to this robosuite install.

    The model is loaded into MuJoCo directly, not into a robosuite environment, so models saved
    by other robosuite versions (whose body and site names robosuite 1.5 would not find) render too.
    """
    from robosuite.environments.base import MujocoEnv

    try:
        # edit_model_xml only rewrites <mesh>/<texture> file paths; it reads nothing from the instance
        return mujoco.MjModel.from_xml_string(MujocoEnv.edit_model_xml(None, xml))
    except Exception as exc:  # XML parse errors and MuJoCo compile errors come in several types
        message = str(exc).splitlines()[0][:160] if str(exc) else type(exc).__name__
        raise VantageError(f"the saved model does not load: {message}") from None


class DemoRenderer:
    """Renders demos of one task from one view, each in its own saved model, in ``scenery``'s looks
    (randomized: a look per rendered demo, drawn from its name).

    Compiling a model (~1.6 s here) and making a GL context (~0.8 s) cost far more than the
    frames of a demo, so the last model and its renderer are kept for the next demo with the
    same XML (all demos recorded by one environment share it).
    """

    def __init__(self, task: str, view: Viewpoint, size: int, profile: str = DEFAULT_RENDER_PROFILE,
                 scenery: Scenery = FIXED_SCENERY) -> None:  # fmt: skip
        self.task = get_task(task)
        self.profile = profile
        self.scenery = scenery
        self.pose = self.task.rig.pose_for(view)
        self.size = size
        self._xml: str | None = None
        self._model: mujoco.MjModel | None = None
        self._renderer: FastRenderer | None = None

    def _load(self, xml: str) -> tuple[mujoco.MjModel, FastRenderer]:
        if xml != self._xml or self._model is None or self._renderer is None:
            self.close()
            model = load_saved_model(xml)
            camera = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, self.task.camera)
            if camera >= 0:  # placed before the renderer is made: a render profile copies the model then
                model.cam_pos[camera] = self.pose.pos
                model.cam_quat[camera] = self.pose.quat_wxyz
            renderer = FastRenderer(model, self.task.camera, self.size, self.size, profile=self.profile,
                                    restylable=self.scenery.randomized)  # fmt: skip
            self._xml, self._model, self._renderer = xml, model, renderer
        return self._model, self._renderer

    def place(self, xml: str, pose: CameraPose) -> CameraRecord:
        """Move the camera of ``xml``'s model to ``pose`` for the next renders; the record of that camera.

        The frame's camera comes from the data's kinematics (``cam_xpos``/``cam_xmat``, recomputed from
        the model at every frame), so moving it in the model is enough: no model or context is rebuilt."""
        model, renderer = self._load(xml)
        model.cam_pos[renderer.camera_id] = pose.pos
        model.cam_quat[renderer.camera_id] = pose.quat_wxyz
        return CameraRecord(pose, float(model.cam_fovy[renderer.camera_id]), self.size, self.size)

    def render(self, name: str, xml: str, states: np.ndarray, look: str | None = None,
               poses: list[CameraPose] | None = None) -> np.ndarray:  # fmt: skip
        """Images (T, size, size, 3) uint8 of a demo's states; a randomized scenery draws them in the look of
        ``look`` (default: the demo's name); ``poses``: the camera's pose at each state (a moving camera)."""
        model, renderer = self._load(xml)
        if poses is not None and len(poses) != len(states):
            raise VantageError(f"data/{name}: {len(poses)} camera poses for {len(states)} states")
        if self.scenery.randomized:
            renderer.restyle(self.scenery.look(look or name))
        nq, nv = int(model.nq), int(model.nv)
        if states.ndim != 2 or states.shape[1] != 1 + nq + nv:
            raise VantageError(
                f"data/{name}: states have shape {states.shape} but the saved model needs (T, {1 + nq + nv}): "
                "the states do not fit the model"
            )
        data = mujoco.MjData(model)
        frames = np.empty((len(states), self.size, self.size, 3), dtype=np.uint8)
        for t, state in enumerate(states):
            data.time, data.qpos[:], data.qvel[:] = state[0], state[1 : 1 + nq], state[1 + nq :]
            if poses is not None:
                model.cam_pos[renderer.camera_id] = poses[t].pos
                model.cam_quat[renderer.camera_id] = poses[t].quat_wxyz
            mujoco.mj_forward(model, data)
            frames[t] = renderer.render(data)
        return frames

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
        self._xml = self._model = self._renderer = None


def _read_demo(source: str, name: str) -> tuple[str, np.ndarray]:
    with h5py.File(source, "r") as f:
        group = f["data"][name]
        return str(group.attrs["model_file"]), group["states"][()]


def _render_demo(source: str, renderer: DemoRenderer, name: str) -> np.ndarray:
    return renderer.render(name, *_read_demo(source, name))


def _render_demo_at(source: str, renderer: DemoRenderer, item: tuple[str, Placement, str]) -> tuple[np.ndarray, dict]:
    """A demo's images from one placement's camera (in the look of the copy it becomes), and that camera's
    record (as a dict: it pickles)."""
    name, placement, copy = item
    xml, states = _read_demo(source, name)
    record = renderer.place(xml, placement.pose)
    return renderer.render(name, xml, states, look=copy), record.as_dict()


def check_render_settings(size: int, workers: int) -> None:
    if size < 8:
        raise VantageError(f"image size {size} is too small: give at least 8, e.g. 84")
    if workers < 1:
        raise SettingError("workers", workers, "give at least 1")


def render_spooled(out: Path, key: str, render_one: Callable[[DemoRenderer, Any], Any], items: list,
                   make_renderer: Callable[[], DemoRenderer], write: Callable[[list], None], *, workers: int, desc: str,
                   progress: bool) -> None:  # fmt: skip
    """Render ``items`` with a renderer per worker into a spool under ``out`` (a stopped render, started again,
    renders only the items it had not), hand the results in order to ``write`` (which writes ``out``), seal it."""
    with spooled(out, key) as spool:
        rendered = map_ordered(render_one, items, make_renderer, workers=workers, desc=desc, unit="demo",
                               progress=progress, spool=spool)  # fmt: skip
        write(rendered)
    seal(out)


def source_demos(source: Path, demos: int | None = None) -> tuple[str, list[str], int]:
    """A source's task, its first ``demos`` demos (all by default) and their frame count; a count the file
    cannot give is one line."""
    if demos is not None and demos < 1:
        raise VantageError(f"demos = {demos}: keep at least one demo")
    with open_dataset(source) as f:
        validate(f, source)
        task = env_args(f)["env_name"]
        every = demo_names(f)
        if demos is not None and demos > len(every):
            raise VantageError(f"{source}: has {len(every)} demos, not {demos}: ask for at most {len(every)}")
        names = every if demos is None else every[:demos]
        return task, names, int(sum(f["data"][n]["states"].shape[0] for n in names))


def render_dataset(
    source: str | os.PathLike[str],
    view: Viewpoint,
    out: str | os.PathLike[str],
    *,
    size: int = 84,
    profile: str = DEFAULT_RENDER_PROFILE,
    workers: int = 1,
    progress: bool = True,
    demos: int | None = None,
    scenery: Scenery = FIXED_SCENERY,
) -> RenderResult:
    """Write a copy of ``source`` whose demos hold ``obs/agentview_image`` rendered from ``view`` with the
    render ``profile`` (recorded in the file: training and evaluation take it from there).

    ``demos`` keeps only the first that many demos (their masks follow): a view's share when K views
    split one budget of demonstrations. ``scenery`` randomized: each demo in a look of its own."""
    source, out = Path(source), Path(out)
    check_render_settings(size, workers)
    task, names, frame_count = source_demos(source, demos)
    check_profile(profile)
    key = render_key(file_digest(source), view, size, profile, demos, scenery)
    # the key check has just opened the file: an unsealed one that has our key is readable, seal it
    if existing_render_key(out) == key and verified(out, unsealed_ok=lambda _path: True):
        return RenderResult(out, reused=True, demos=len(names), frames=frame_count)

    def write(rendered: list) -> None:
        images = dict(zip(names, rendered, strict=True))
        write_rendered(source, out, names, images, view, key, size, profile, whole=demos is None, scenery=scenery)

    render_spooled(out, key, partial(_render_demo, str(source)), names,
                   partial(DemoRenderer, task, view, size, profile, scenery), write,
                   workers=workers, desc=f"render {view}", progress=progress)  # fmt: skip
    return RenderResult(out, reused=False, demos=len(names), frames=frame_count)


def write_rendered(
    source: Path,
    out: Path,
    names: list[str],
    images: dict[str, np.ndarray],
    view: Viewpoint,
    key: str,
    size: int,
    profile: str,
    *,
    whole: bool,
    scenery: Scenery = FIXED_SCENERY,
) -> None:
    """``out``, atomically: ``source`` (all of it, or only ``names`` and their masks) with each demo's frames."""
    with atomic_path(out) as tmp, open_dataset(source) as src, h5py.File(tmp, "w") as dst:
        if whole:
            for name in src:
                src.copy(src[name], dst, name=name)
        else:
            copy_subset(src, dst, names)
        data = dst["data"]
        for name in names:
            write_images(dst["data"][name].require_group("obs"), images[name])
            dst["data"][name].attrs["vantage_view"] = view.as_list()
        data.attrs["vantage_views"] = json.dumps([view.as_list()])
        record_render(data, source, key, size, profile, scenery)
        dst.flush()


def record_render(data: h5py.Group, source: Path, key: str, size: int, profile: str, scenery: Scenery) -> None:
    """What drew a rendered file, in its data group: its render key, image size, render profile, source file
    and, for a randomized scenery only, the scenery (a fixed arena's files keep their bytes)."""
    data.attrs["vantage_render_key"] = key
    data.attrs["vantage_image_size"] = size
    data.attrs["vantage_render_profile"] = profile
    data.attrs["vantage_source"] = source.name
    if scenery.randomized:
        data.attrs["vantage_scenery"] = json.dumps(scenery.as_dict())


def camera_plan_key(source_digest: str, plan: CameraPlan, placements: list[list[Placement]], size: int,
                    profile: str, scenery: Scenery = FIXED_SCENERY) -> str:  # fmt: skip
    """Key of a rendering with a camera per demonstration: the source, the plan and the poses it drew."""
    poses = [[p.pose.as_dict() for p in demo] for demo in placements]
    fields = {"source": source_digest, "cameras": plan.as_dict(), "poses": json_digest(poses, 24), "size": size,
              "format": FORMAT_VERSION, "profile": profile, "protocol": protocols.version("render"),
              **scenery.record_fields()}  # fmt: skip
    return json_digest(fields, 24)


def render_with_cameras(
    source: str | os.PathLike[str],
    plan: CameraPlan,
    out: str | os.PathLike[str],
    *,
    size: int = 84,
    profile: str = DEFAULT_RENDER_PROFILE,
    workers: int = 1,
    progress: bool = True,
    scenery: Scenery = FIXED_SCENERY,
) -> RenderResult:
    """Write the first ``plan.demos`` demos of ``source``, each rendered from its own camera(s) drawn by ``plan``
    (randomized ``scenery``: each copy in a look of its own).

    Demo i's view j becomes ``demo_{i·m + j}`` (m = ``plan.views_per_demo``), a copy of the trajectory with
    ``vantage_source_demo``, its ``vantage_camera`` record and, for a view of Θ, its ``vantage_view``; a copy
    goes to the mask its source demo is in. Resumable and found again by key as :func:`render_dataset` is."""
    source, out = Path(source), Path(out)
    check_render_settings(size, workers)
    task, names, frames = source_demos(source, plan.demos)
    frame_count = frames * plan.views_per_demo
    check_profile(profile)
    placements = draw_cameras(plan, get_task(task).rig)
    key = camera_plan_key(file_digest(source), plan, placements, size, profile, scenery)
    if existing_render_key(out) == key and verified(out, unsealed_ok=lambda _path: True):
        return RenderResult(out, reused=True, demos=plan.rendered, frames=frame_count)
    pairs = [(name, placement) for name, demo in zip(names, placements, strict=True) for placement in demo]
    items = [(name, placement, f"demo_{k}") for k, (name, placement) in enumerate(pairs)]

    def write(rendered: list) -> None:
        _write_with_cameras(source, out, items, rendered, plan, key, size, profile, scenery)

    render_spooled(out, key, partial(_render_demo_at, str(source)), items,
                   partial(DemoRenderer, task, Viewpoint(0.0, 0.0), size, profile, scenery), write,
                   workers=workers, desc=f"render {plan.kind} cameras", progress=progress)  # fmt: skip
    return RenderResult(out, reused=False, demos=plan.rendered, frames=frame_count)


def _write_with_cameras(
    source: Path,
    out: Path,
    items: list[tuple[str, Placement, str]],
    rendered: list[tuple[np.ndarray, dict]],
    plan: CameraPlan,
    key: str,
    size: int,
    profile: str,
    scenery: Scenery,
) -> None:
    """``out``, atomically: a demo group per (source demo, camera), masks following the source demos."""
    with atomic_path(out) as tmp, open_dataset(source) as src, h5py.File(tmp, "w") as dst:
        data = _copy_metadata(src, dst)
        masks: dict[str, list[str]] = {"train": [], "valid": []}
        in_valid = set(read_mask(src, "valid"))
        views: list[list[float]] = []
        for (name, placement, copy), (images, record) in zip(items, rendered, strict=True):
            src.copy(src["data"][name], data, name=copy)
            group = data[copy]
            write_images(group.require_group("obs"), images)
            write_camera(group, CameraRecord.from_dict(record))
            group.attrs["vantage_source_demo"] = name
            if placement.view is None:
                group.attrs.pop("vantage_view", None)  # a view the source demo may carry is not this camera's
            else:
                group.attrs["vantage_view"] = placement.view.as_list()
                if placement.view.as_list() not in views:
                    views.append(placement.view.as_list())
            masks["valid" if name in in_valid else "train"].append(copy)
        data.attrs["total"] = int(sum(data[n]["actions"].shape[0] for n in data))
        data.attrs["vantage_demos_kept"] = len(items)
        data.attrs["vantage_views"] = json.dumps(views)
        data.attrs["vantage_camera_plan"] = json.dumps(plan.as_dict())
        record_render(data, source, key, size, profile, scenery)
        write_masks(dst, masks)
        dst.flush()
