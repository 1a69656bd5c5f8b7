"""Import: a LeRobot v3.0 folder (Vantage's or anyone's) as a robomimic HDF5 whose camera is
``obs/agentview_image``, cropped square and resized when asked."""

from __future__ import annotations

import io
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from vantage.cameras import CAMERA_KEY, CameraRecord
from vantage.data.camera_records import CAMERA_ATTR, write_camera
from vantage.data.hdf5 import (
    train_valid_split,
    write_images,
    write_masks,
)
from vantage.data.lerobot.layout import CAMERA_POSE_FEATURE, CAMERA_PREFIX, DATA_PATH, VIDEO_PATH
from vantage.errors import VantageError
from vantage.fileio import atomic_path
from vantage.viewpoints import CameraPose


@dataclass(frozen=True)
class LeRobotImport:
    """What ``import_lerobot`` wrote."""

    path: Path
    episodes: int
    frames: int
    camera: str
    fps: int
    written_by_vantage: bool


@dataclass(frozen=True)
class _Episode:
    index: int
    length: int
    task: str
    data_file: Path
    from_index: int
    video: tuple[Path, float] | None  # file and from_timestamp, for a video camera
    extra: dict[str, Any]


def import_lerobot(
    folder: str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    camera: str | None = None,
    size: int | None = None,
) -> LeRobotImport:
    """Write the LeRobot v3.0 dataset in ``folder`` as a Vantage (robomimic) HDF5 ``out`` (atomically).

    ``camera`` names the camera feature to keep (``observation.images.front`` or just ``front``); it
    may be left out when the folder has one camera. ``size`` crops the frames to a centred square and
    resizes them to ``size`` × ``size`` (required when the camera's frames are not square).
    """
    import pyarrow.parquet as pq

    root = Path(folder)
    info = _read_info(root)
    features: dict[str, Any] = info["features"]
    fps = int(info.get("fps") or 0)
    if fps <= 0:
        raise VantageError(f"{root / 'meta/info.json'}: no positive fps: the metadata is damaged")
    camera_key = _pick_camera(root, features, camera)
    height, width = _frame_shape(features[camera_key])
    if size is None and height != width:
        raise VantageError(f"{root}: {camera_key} frames are {width}×{height}, not square: give --size N to crop them")
    vantage = info.get("vantage") or {}
    tasks = _read_tasks(root)
    episodes = _read_episodes(root, info, camera_key, tasks)
    tables: dict[Path, Any] = {}
    for episode in episodes:
        if episode.data_file not in tables:
            if not episode.data_file.is_file():
                raise VantageError(f"{episode.data_file}: missing (named by meta/episodes): the dataset is incomplete")
            tables[episode.data_file] = pq.read_table(episode.data_file)
    for path, table in tables.items():
        for column in ("action", "episode_index"):
            if column not in table.column_names:
                raise VantageError(f"{path}: no {column!r} column: not a LeRobot data file")
    state_keys = _state_layout(features) if vantage else None
    frames_of = _frames(root, features[camera_key]["dtype"], camera_key, episodes, fps)

    with atomic_path(out, suffix=".hdf5") as tmp, h5py.File(tmp, "w") as dst:
        data = dst.create_group("data")
        names, total = [], 0
        for episode in episodes:
            rows = _episode_rows(tables[episode.data_file], episode)
            name = str(episode.extra.get("vantage/demo") or f"demo_{len(names)}")
            group = data.create_group(name)
            group.create_dataset("actions", data=_column(rows, "action"))
            obs = group.create_group("obs")
            images = frames_of(episode, rows)
            if size is not None:
                images = _square(images, size)
            write_images(obs, images)
            _write_low_dim(obs, rows, features, state_keys)
            if "next.reward" in rows.column_names:
                group.create_dataset("rewards", data=_column(rows, "next.reward"))
            if "next.done" in rows.column_names:
                group.create_dataset("dones", data=_column(rows, "next.done").astype(np.float64))
            if "sim_state" in rows.column_names:
                group.create_dataset("states", data=_column(rows, "sim_state"))
            attrs = json.loads(episode.extra.get("vantage/attrs") or "{}")
            for key, value in {**attrs, "num_samples": episode.length}.items():
                group.attrs[key] = value
            record, moving = _camera_of(rows, features[camera_key], (height, width), images.shape[1:3])
            if CAMERA_ATTR not in attrs and record is not None:
                write_camera(group, record)
            if moving is not None:  # a moving camera: its pose at every frame, as a render along a path keeps it
                group.require_group("obs").create_dataset(CAMERA_KEY, data=moving)
            names.append(name)
            total += episode.length
        for key, value in (vantage.get("data_attrs") or {}).items():
            data.attrs[key] = value
        if not vantage:
            data.attrs["env_args"] = json.dumps({"env_name": episodes[0].task, "type": None, "env_kwargs": {}})
            data.attrs["vantage_low_dim_keys"] = json.dumps(["state"] if "observation.state" in features else [])
            data.attrs["vantage_views"] = "[]"
        data.attrs["total"] = total
        data.attrs["vantage_fps"] = fps
        data.attrs["vantage_imported_from"] = root.name
        data.attrs["vantage_lerobot_camera"] = camera_key
        if size is not None:
            data.attrs["vantage_image_size"] = size
        masks = vantage.get("masks")
        if masks:
            write_masks(dst, {m: [names[i] for i in masks.get(m, [])] for m in ("train", "valid")})
        else:
            write_masks(dst, train_valid_split(names, 0.1, seed=0))
    return LeRobotImport(Path(out), len(episodes), total, camera_key, fps, bool(vantage))


def _camera_of(
    rows: Any, feature: dict[str, Any], original: tuple[int, int], size: tuple[int, ...]
) -> tuple[CameraRecord | None, np.ndarray | None]:
    """The episode's camera from its per-frame pose and its camera feature's field of view, where the
    folder records both and a square crop kept the frames' full height (the vertical field of view is
    then the source's): its first frame's camera, and its pose at every frame where the camera moved."""
    fovy = (feature.get("info") or {}).get("camera.fovy_deg")
    if CAMERA_POSE_FEATURE not in rows.column_names or fovy is None or original[0] > original[1]:
        return None, None
    poses = _column(rows, CAMERA_POSE_FEATURE)
    if poses.ndim != 2 or poses.shape[1] != 7 or not np.all(np.isfinite(poses)):
        return None, None
    pose = CameraPose(tuple(float(x) for x in poses[0, :3]), tuple(float(x) for x in poses[0, 3:]))
    height, width = (int(n) for n in size)
    moving = None if np.allclose(poses, poses[0], atol=1e-6) else poses.astype(np.float64)
    return CameraRecord(pose, float(fovy), width, height), moving


def _read_info(root: Path) -> dict[str, Any]:
    path = root / "meta" / "info.json"
    if not root.is_dir():
        raise VantageError(f"{root}: no such folder: give a LeRobot dataset folder")
    if not path.is_file():
        raise VantageError(f"{path}: missing: not a LeRobot dataset folder (expected meta/info.json)")
    try:
        info = json.loads(path.read_text())
    except (ValueError, UnicodeDecodeError):
        raise VantageError(f"{path}: not JSON: the metadata is damaged") from None
    version = str(info.get("codebase_version", ""))
    if not version.startswith("v3."):
        raise VantageError(
            f"{path}: codebase_version {version or 'missing'}, not v3.x: convert it with LeRobot's "
            "convert_dataset_v21_to_v30 first"
        )
    if not isinstance(info.get("features"), dict):
        raise VantageError(f"{path}: no features: the metadata is damaged")
    return info


def _pick_camera(root: Path, features: dict[str, Any], camera: str | None) -> str:
    cameras = [k for k, f in features.items() if isinstance(f, dict) and f.get("dtype") in ("video", "image")]
    if not cameras:
        raise VantageError(f"{root}: no camera feature (dtype video or image): a visuomotor policy needs one")
    if camera is None:
        if len(cameras) > 1:
            raise VantageError(f"{root}: {len(cameras)} cameras ({', '.join(cameras)}): pick one with --camera")
        return cameras[0]
    for key in cameras:
        if camera in (key, key.removeprefix(CAMERA_PREFIX)):
            return key
    raise VantageError(f"{root}: no camera {camera!r}: choose one of {', '.join(cameras)}")


def _frame_shape(feature: dict[str, Any]) -> tuple[int, int]:
    shape, names = list(feature.get("shape", [])), feature.get("names") or []
    if len(shape) != 3:
        raise VantageError(f"camera feature shape {shape}: expected three dimensions")
    if list(names)[:1] == ["channels"] or (shape[0] == 3 and shape[2] != 3):
        return int(shape[1]), int(shape[2])
    return int(shape[0]), int(shape[1])


def _read_tasks(root: Path) -> dict[int, str]:
    import pyarrow.parquet as pq

    path = root / "meta" / "tasks.parquet"
    if not path.is_file():
        raise VantageError(f"{path}: missing: the dataset is incomplete")
    table = pq.read_table(path)
    text_column = "task" if "task" in table.column_names else "__index_level_0__"
    if text_column not in table.column_names or "task_index" not in table.column_names:
        raise VantageError(f"{path}: no task / task_index columns: not a LeRobot tasks table")
    return dict(zip(table["task_index"].to_pylist(), table[text_column].to_pylist(), strict=True))


def _read_episodes(root: Path, info: dict[str, Any], camera_key: str, tasks: dict[int, str]) -> list[_Episode]:
    import pyarrow.parquet as pq

    files = sorted((root / "meta" / "episodes").glob("chunk-*/file-*.parquet"))
    if not files:
        raise VantageError(f"{root / 'meta/episodes'}: no episode tables: the dataset is incomplete")
    data_template = info.get("data_path") or DATA_PATH
    video_template = info.get("video_path") or VIDEO_PATH
    is_video = info["features"][camera_key]["dtype"] == "video"
    episodes = []
    for file in files:
        for row in pq.read_table(file).to_pylist():
            try:
                data_file = root / data_template.format(
                    chunk_index=row["data/chunk_index"], file_index=row["data/file_index"]
                )
                video = None
                if is_video:
                    video_file = root / video_template.format(
                        video_key=camera_key,
                        chunk_index=row[f"videos/{camera_key}/chunk_index"],
                        file_index=row[f"videos/{camera_key}/file_index"],
                    )
                    video = (video_file, float(row[f"videos/{camera_key}/from_timestamp"]))
                task = (row.get("tasks") or [tasks.get(0, "task")])[0]
                episodes.append(_Episode(int(row["episode_index"]), int(row["length"]), str(task), data_file,
                                         int(row["dataset_from_index"]), video,
                                         {k: v for k, v in row.items() if k.startswith("vantage/")}))  # fmt: skip
            except KeyError as exc:
                raise VantageError(f"{file}: episode rows lack {exc}: not a LeRobot v3.0 episode table") from None
    if not episodes:
        raise VantageError(f"{root / 'meta/episodes'}: no episodes")
    return sorted(episodes, key=lambda e: e.index)


def _episode_rows(table: Any, episode: _Episode) -> Any:
    import pyarrow.compute as pc

    rows = table.filter(pc.equal(table["episode_index"], episode.index))
    if rows.num_rows != episode.length:
        raise VantageError(
            f"{episode.data_file}: episode {episode.index} has {rows.num_rows} frames, meta/episodes says "
            f"{episode.length}: the dataset is inconsistent"
        )
    if "frame_index" in rows.column_names:
        rows = rows.sort_by("frame_index")
    return rows


def _column(rows: Any, name: str) -> np.ndarray:
    """A column as a numpy array: (frames,) for scalars, (frames, d) for fixed or variable lists."""
    import pyarrow as pa

    column = rows[name].combine_chunks()
    kind = column.type
    if pa.types.is_list(kind) or pa.types.is_large_list(kind) or pa.types.is_fixed_size_list(kind):
        flat = column.flatten().to_numpy(zero_copy_only=False)
        return flat.reshape(len(column), -1)
    return column.to_numpy(zero_copy_only=False)


def _state_layout(features: dict[str, Any]) -> dict[str, list[tuple[str, int]]]:
    """For a folder Vantage wrote: which obs keys each state feature's entries came from (by name)."""
    layout: dict[str, list[tuple[str, int]]] = {}
    for feature in ("observation.state", "observation.environment_state"):
        names = (features.get(feature) or {}).get("names") or []
        keys: list[tuple[str, int]] = []
        for name in names:
            key = str(name).rsplit(".", 1)[0]
            if keys and keys[-1][0] == key:
                keys[-1] = (key, keys[-1][1] + 1)
            else:
                keys.append((key, 1))
        if keys:
            layout[feature] = keys
    return layout


def _write_low_dim(obs: h5py.Group, rows: Any, features: dict[str, Any], layout: dict | None) -> None:
    for feature in ("observation.state", "observation.environment_state"):
        if feature not in rows.column_names:
            continue
        values = _column(rows, feature)
        if layout is None:  # a folder from elsewhere: the state vector whole
            if feature == "observation.state":
                obs.create_dataset("state", data=values)
            continue
        start = 0
        for key, width in layout.get(feature, []):
            obs.create_dataset(key, data=values[:, start : start + width])
            start += width


def _frames(root: Path, dtype: str, camera_key: str, episodes: list[_Episode], fps: int):
    """A function from an episode (and its data rows) to its frames (length, H, W, 3) uint8."""
    if dtype == "image":

        def from_parquet(episode: _Episode, rows: Any) -> np.ndarray:
            from PIL import Image

            if camera_key not in rows.column_names:
                raise VantageError(f"{episode.data_file}: no {camera_key!r} column for an image feature")
            images = []
            for cell in rows[camera_key].to_pylist():
                blob = cell.get("bytes") if isinstance(cell, dict) else None
                source = io.BytesIO(blob) if blob else root / str((cell or {}).get("path"))
                images.append(np.asarray(Image.open(source).convert("RGB")))
            return np.stack(images)

        return from_parquet
    cache: dict[Path, dict[int, np.ndarray]] = {}

    def from_video(episode: _Episode, rows: Any) -> np.ndarray:
        path, start = episode.video
        if path not in cache:
            cache.clear()  # one file decoded at a time: episodes are read in order
            cache[path] = _decode(path, fps, [e for e in episodes if e.video and e.video[0] == path])
        first = round(start * fps)
        frames = cache[path]
        missing = [i for i in range(first, first + episode.length) if i not in frames]
        if missing:
            raise VantageError(
                f"{path}: episode {episode.index} needs {episode.length} frames from {start:.3f} s, "
                f"{len(missing)} are not in the video: the dataset is inconsistent"
            )
        return np.stack([frames.pop(i) for i in range(first, first + episode.length)])

    return from_video


def _decode(path: Path, fps: int, episodes: list[_Episode]) -> dict[int, np.ndarray]:
    """The frames of ``path`` that ``episodes`` need, by frame number (timestamp × fps)."""
    import av

    if not path.is_file():
        raise VantageError(f"{path}: missing (named by meta/episodes): the dataset is incomplete")
    wanted: set[int] = set()
    for e in episodes:
        first = round(e.video[1] * fps)
        wanted.update(range(first, first + e.length))
    frames: dict[int, np.ndarray] = {}
    try:
        with av.open(str(path)) as container:
            for frame in container.decode(video=0):
                number = round(float(frame.time) * fps)
                if number in wanted:
                    frames[number] = frame.to_ndarray(format="rgb24")
    except av.error.FFmpegError as exc:
        raise VantageError(f"{path}: not a readable video ({exc}): re-export it") from None
    return frames


def _square(images: np.ndarray, size: int) -> np.ndarray:
    """Centre-crop frames to a square and resize them to ``size`` pixels (area filter)."""
    from PIL import Image

    h, w = images.shape[1:3]
    side = min(h, w)
    top, left = (h - side) // 2, (w - side) // 2
    out = [
        np.asarray(Image.fromarray(im[top : top + side, left : left + side]).resize((size, size), Image.BOX))
        for im in images
    ]
    return np.stack(out)
