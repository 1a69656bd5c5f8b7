"""LeRobot datasets (format v3.0) in and out of Vantage's robomimic HDF5.

The v3.0 layout, as LeRobot records it and the Hugging Face Hub serves it::

    meta/info.json                  codebase_version "v3.0", fps, features, path templates, totals
    meta/stats.json                 per feature: min, max, mean, std, count
    meta/tasks.parquet              the task strings (pandas index ``task``) and their ``task_index``
    meta/episodes/chunk-000/file-000.parquet
                                    a row per episode: length, tasks, its data file and row range, and
                                    per camera its video file and [from_timestamp, to_timestamp)
    data/chunk-000/file-000.parquet a row per frame: every feature that is not a video
    videos/<camera>/chunk-000/file-000.mp4
                                    a camera's frames, the episodes back to back

**Export** keeps every array of a Vantage file: the camera's frames (``observation.images.<camera>``:
H.264 in an MP4, or PNG frames inside the parquet with ``images="png"``, which is lossless), the
robot's low-dim keys as ``observation.state`` and the others as ``observation.environment_state``
(each entry named ``<key>.<i>``, so an import splits them back), ``action``, ``next.reward``,
``next.done``, the simulator states as ``sim_state``, and what only Vantage reads (env_args, masks,
render provenance) under ``vantage`` in info.json, each demo's attributes and model XML in the
episode table's ``vantage/attrs`` column. Arrays keep their dtype (float64 stays float64).

**Import** writes the named camera as ``obs/agentview_image`` (the key every policy reads), cropped
to a square and resized when ``size`` is given. A folder Vantage did not write keeps its
``observation.state`` whole as ``obs/state`` and records that key as the file's low-dim input; it
has no simulator states, which training and fine-tuning do not need.

Only pyarrow and PyAV are used (the formats' own libraries): the ``lerobot`` dataset package
requires numpy ≥ 2, which robosuite's and torch's pins here do not allow.
"""

from __future__ import annotations

import io
import json
import os
from collections.abc import Iterator
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any, Literal

import h5py
import numpy as np

from vantage.data.hdf5 import (
    IMAGE_KEY,
    demo_names,
    env_args,
    open_dataset,
    read_mask,
    train_valid_split,
    validate,
    write_images,
    write_masks,
)
from vantage.errors import VantageError
from vantage.fileio import atomic_dir, atomic_path

CODEBASE_VERSION = "v3.0"
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
EPISODES_PATH = "meta/episodes/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
#: the columns LeRobot adds to every frame
INDEX_FEATURES = {
    "timestamp": {"dtype": "float32", "shape": [1], "names": None},
    "frame_index": {"dtype": "int64", "shape": [1], "names": None},
    "episode_index": {"dtype": "int64", "shape": [1], "names": None},
    "index": {"dtype": "int64", "shape": [1], "names": None},
    "task_index": {"dtype": "int64", "shape": [1], "names": None},
}
CAMERA_PREFIX = "observation.images."
VIDEO_CODEC = "libx264"  # H.264, yuv420p: what every player and LeRobot's decoders read
DEFAULT_CRF = 10  # H.264 quality (0 best, 51 worst); BENCHMARKS.md measures the loss
ImageFormat = Literal["video", "png"]


def is_lerobot_folder(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is a folder with LeRobot metadata (``meta/info.json``)."""
    return (Path(path) / "meta" / "info.json").is_file()


# --------------------------------------------------------------------------------------- export


@dataclass(frozen=True)
class _StateGroup:
    """One vector feature assembled from several low-dim obs keys."""

    feature: str
    keys: tuple[tuple[str, int], ...]

    @property
    def names(self) -> list[str]:
        return [f"{key}.{i}" for key, width in self.keys for i in range(width)]


def _state_groups(obs: h5py.Group) -> list[_StateGroup]:
    low_dim = [(k, int(obs[k].shape[1])) for k in obs if obs[k].ndim == 2]
    robot = tuple(item for item in low_dim if item[0].startswith("robot"))
    rest = tuple(item for item in low_dim if not item[0].startswith("robot"))
    groups = [_StateGroup("observation.state", robot), _StateGroup("observation.environment_state", rest)]
    return [g for g in groups if g.keys]


def export_lerobot(
    source: str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    images: ImageFormat = "video",
    crf: int = DEFAULT_CRF,
) -> Path:
    """Write the Vantage (robomimic) dataset ``source`` as a LeRobot v3.0 folder ``out`` (atomically)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    if images not in ("video", "png"):
        raise VantageError(f"images={images!r}: choose video or png")
    source = Path(source)
    with open_dataset(source) as f:
        validate(f, source, states=False)
        data, names = f["data"], demo_names(f)
        meta = env_args(f)
        fps = int(meta.get("env_kwargs", {}).get("control_freq", 20))
        first = data[names[0]]
        obs0 = first.get("obs", {})
        camera = IMAGE_KEY.removesuffix("_image") if IMAGE_KEY in obs0 else None
        camera_key = CAMERA_PREFIX + camera if camera else None
        groups = _state_groups(obs0) if len(obs0) else []
        has = {key: key in first for key in ("rewards", "dones", "states")}
        lengths = [int(data[n]["actions"].shape[0]) for n in names]
        starts = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(int)
        total = int(sum(lengths))

        features: dict[str, Any] = {}
        columns: dict[str, Any] = {}
        stats: dict[str, dict[str, Any]] = {}

        def add_vector(name: str, arrays: list[np.ndarray], names_: list[str] | None) -> None:
            values = np.concatenate(arrays, axis=0)
            dtype = str(values.dtype)
            features[name] = {"dtype": dtype, "shape": [int(values.shape[1])], "names": names_}
            columns[name] = pa.FixedSizeListArray.from_arrays(pa.array(values.reshape(-1)), int(values.shape[1]))
            stats[name] = _stats(values)

        def add_scalar(name: str, arrays: list[np.ndarray], dtype: str) -> None:
            values = np.concatenate(arrays).astype(dtype)
            features[name] = {"dtype": dtype, "shape": [1], "names": None}
            columns[name] = pa.array(values)
            stats[name] = _stats(values.reshape(-1, 1).astype(np.float64))

        for group in groups:
            parts = [np.concatenate([data[n]["obs"][k][()] for k, _ in group.keys], axis=1) for n in names]
            add_vector(group.feature, parts, group.names)
        add_vector("action", [data[n]["actions"][()] for n in names], None)
        if has["rewards"]:
            add_scalar("next.reward", [data[n]["rewards"][()] for n in names], str(first["rewards"].dtype))
        if has["dones"]:
            add_scalar("next.done", [data[n]["dones"][()] for n in names], "bool")
        if has["states"]:
            add_vector("sim_state", [data[n]["states"][()] for n in names], None)
        frame_index = np.concatenate([np.arange(n) for n in lengths])
        columns["timestamp"] = pa.array((frame_index / fps).astype(np.float32))
        columns["frame_index"] = pa.array(frame_index.astype(np.int64))
        columns["episode_index"] = pa.array(np.repeat(np.arange(len(names)), lengths).astype(np.int64))
        columns["index"] = pa.array(np.arange(total, dtype=np.int64))
        columns["task_index"] = pa.array(np.zeros(total, dtype=np.int64))
        features.update(INDEX_FEATURES)

        with atomic_dir(out) as root:
            video_meta: dict[str, Any] = {}
            if camera_key:
                height, width = (int(x) for x in obs0[IMAGE_KEY].shape[1:3])
                frames = (data[n]["obs"][IMAGE_KEY][i] for n in names for i in range(data[n]["actions"].shape[0]))
                shape = {"dtype": "video" if images == "video" else "image", "shape": [height, width, 3],
                         "names": ["height", "width", "channels"]}  # fmt: skip
                if images == "video":
                    path = root / VIDEO_PATH.format(video_key=camera_key, chunk_index=0, file_index=0)
                    stats[camera_key] = _write_video(frames, path, fps, crf)
                    shape["info"] = {"video.fps": fps, "video.height": height, "video.width": width,
                                     "video.channels": 3, "video.codec": "h264", "video.pix_fmt": "yuv420p",
                                     "video.is_depth_map": False, "has_audio": False}  # fmt: skip
                    video_meta = {
                        f"videos/{camera_key}/chunk_index": [0] * len(names),
                        f"videos/{camera_key}/file_index": [0] * len(names),
                        f"videos/{camera_key}/from_timestamp": [float(s / fps) for s in starts],
                        f"videos/{camera_key}/to_timestamp": [
                            float((s + n) / fps) for s, n in zip(starts, lengths, strict=True)
                        ],
                    }
                else:
                    pngs, stats[camera_key] = _png_frames(frames)
                    struct = pa.struct([("bytes", pa.binary()), ("path", pa.string())])
                    columns[camera_key] = pa.array([{"bytes": b, "path": None} for b in pngs], type=struct)
                features = {camera_key: shape, **features}
            data_file = root / DATA_PATH.format(chunk_index=0, file_index=0)
            data_file.parent.mkdir(parents=True)
            pq.write_table(pa.table({k: columns[k] for k in features if k in columns}), data_file)

            demo_attrs = [json.dumps(_jsonable(dict(data[n].attrs))) for n in names]
            episodes = {
                "episode_index": list(range(len(names))),
                "tasks": [[meta["env_name"]]] * len(names),
                "length": lengths,
                "data/chunk_index": [0] * len(names),
                "data/file_index": [0] * len(names),
                "dataset_from_index": [int(s) for s in starts],
                "dataset_to_index": [int(s + n) for s, n in zip(starts, lengths, strict=True)],
                **video_meta,
                "meta/episodes/chunk_index": [0] * len(names),
                "meta/episodes/file_index": [0] * len(names),
                "vantage/demo": names,
                "vantage/attrs": demo_attrs,
            }
            episodes_file = root / EPISODES_PATH.format(chunk_index=0, file_index=0)
            episodes_file.parent.mkdir(parents=True)
            pq.write_table(pa.table(episodes), episodes_file)
            _write_tasks(root / "meta" / "tasks.parquet", [meta["env_name"]])
            index_of = {n: i for i, n in enumerate(names)}
            info = {
                "codebase_version": CODEBASE_VERSION,
                "robot_type": _robot_type(meta),
                "total_episodes": len(names),
                "total_frames": total,
                "total_tasks": 1,
                "chunks_size": 1000,
                "data_files_size_in_mb": 100,
                "video_files_size_in_mb": 200,
                "fps": fps,
                "splits": {"train": f"0:{len(names)}"},
                "data_path": DATA_PATH,
                "video_path": VIDEO_PATH if camera_key and images == "video" else None,
                "features": features,
                "vantage": {
                    "format": 1,
                    "camera": camera_key,
                    "data_attrs": _jsonable(dict(data.attrs)),
                    "masks": {m: [index_of[d] for d in read_mask(f, m)] for m in ("train", "valid")},
                    "images": images,
                    "crf": crf if images == "video" else None,
                },
            }
            (root / "meta" / "info.json").write_text(json.dumps(info, indent=2))
            (root / "meta" / "stats.json").write_text(json.dumps(stats, indent=2))
    return Path(out)


def _robot_type(meta: dict[str, Any]) -> str | None:
    robots = meta.get("env_kwargs", {}).get("robots")
    if isinstance(robots, list) and robots:
        return str(robots[0])
    return str(robots) if robots else None


def _jsonable(attrs: dict[str, Any]) -> dict[str, Any]:
    """HDF5 attributes as JSON values (numpy scalars and bytes converted)."""
    out: dict[str, Any] = {}
    for key, value in attrs.items():
        if isinstance(value, bytes):
            value = value.decode()
        elif isinstance(value, np.generic):
            value = value.item()
        elif isinstance(value, np.ndarray):
            value = value.tolist()
        out[key] = value
    return out


def _stats(values: np.ndarray) -> dict[str, Any]:
    """LeRobot's per-feature statistics of a (frames, dims) array."""
    v = values.astype(np.float64)
    return {"min": v.min(0).tolist(), "max": v.max(0).tolist(), "mean": v.mean(0).tolist(),
            "std": v.std(0).tolist(), "count": [int(v.shape[0])]}  # fmt: skip


class _ImageStats:
    """Per-channel statistics of frames scaled to [0, 1], shaped (3, 1, 1) as LeRobot keeps them."""

    def __init__(self) -> None:
        self.n, self.sum, self.sq = 0, np.zeros(3), np.zeros(3)
        self.lo, self.hi = np.full(3, np.inf), np.full(3, -np.inf)

    def add(self, frame: np.ndarray) -> None:
        x = frame.reshape(-1, 3).astype(np.float64) / 255.0
        self.n += x.shape[0]
        self.sum += x.sum(0)
        self.sq += (x**2).sum(0)
        self.lo, self.hi = np.minimum(self.lo, x.min(0)), np.maximum(self.hi, x.max(0))

    def result(self, frames: int) -> dict[str, Any]:
        mean = self.sum / max(self.n, 1)
        std = np.sqrt(np.maximum(self.sq / max(self.n, 1) - mean**2, 0))

        def shaped(a: np.ndarray) -> list:
            return a.reshape(3, 1, 1).tolist()

        return {"min": shaped(self.lo), "max": shaped(self.hi), "mean": shaped(mean), "std": shaped(std),
                "count": [frames]}  # fmt: skip


def _write_video(frames: Iterator[np.ndarray], path: Path, fps: int, crf: int) -> dict[str, Any]:
    """Encode ``frames`` (H, W, 3 uint8) back to back into one H.264 MP4; their statistics."""
    import av

    path.parent.mkdir(parents=True, exist_ok=True)
    stats, count = _ImageStats(), 0
    with av.open(str(path), "w") as container:
        stream = None
        for frame in frames:
            if stream is None:
                stream = container.add_stream(VIDEO_CODEC, rate=fps)
                stream.height, stream.width = frame.shape[:2]
                stream.pix_fmt = "yuv420p"
                stream.time_base = Fraction(1, fps)
                stream.options = {"crf": str(crf), "g": "2"}  # short GOPs: a frame decodes from its neighbours
            picture = av.VideoFrame.from_ndarray(np.ascontiguousarray(frame), format="rgb24")
            picture.pts = count
            container.mux(stream.encode(picture))
            stats.add(frame)
            count += 1
        if stream is not None:
            container.mux(stream.encode())
    return stats.result(count)


def _png_frames(frames: Iterator[np.ndarray]) -> tuple[list[bytes], dict[str, Any]]:
    from PIL import Image

    stats, out = _ImageStats(), []
    for frame in frames:
        buffer = io.BytesIO()
        Image.fromarray(frame).save(buffer, format="PNG")
        out.append(buffer.getvalue())
        stats.add(frame)
    return out, stats.result(len(out))


def _write_tasks(path: Path, tasks: list[str]) -> None:
    """``meta/tasks.parquet`` as pandas writes it (the task strings are the index), without pandas."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.table({"task_index": pa.array(range(len(tasks)), pa.int64()), "task": pa.array(tasks, pa.string())})
    pandas_meta = {
        "index_columns": ["task"],
        "column_indexes": [],
        "columns": [
            {
                "name": "task_index",
                "field_name": "task_index",
                "pandas_type": "int64",
                "numpy_type": "int64",
                "metadata": None,
            },
            {"name": "task", "field_name": "task", "pandas_type": "unicode", "numpy_type": "object", "metadata": None},
        ],
        "creator": {"library": "pyarrow", "version": pa.__version__},
        "pandas_version": "2.2.3",
    }
    pq.write_table(table.replace_schema_metadata({"pandas": json.dumps(pandas_meta)}), path)


# --------------------------------------------------------------------------------------- import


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
