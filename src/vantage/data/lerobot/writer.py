"""Export: a Vantage robomimic HDF5 as a LeRobot v3.0 folder, every array kept (frames as H.264 or PNG)."""

from __future__ import annotations

import io
import json
import os
from collections.abc import Iterator
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from vantage.cameras import CAMERA_KEY, pose_vector
from vantage.data.camera_records import demo_camera, per_step_poses
from vantage.data.hdf5 import (
    IMAGE_KEY,
    demo_names,
    env_args,
    open_dataset,
    read_mask,
    validate,
)
from vantage.data.lerobot.layout import (
    CAMERA_POSE_FEATURE,
    CAMERA_PREFIX,
    CODEBASE_VERSION,
    DATA_PATH,
    DEFAULT_CRF,
    EPISODES_PATH,
    INDEX_FEATURES,
    POSE_NAMES,
    VIDEO_CODEC,
    VIDEO_PATH,
    ImageFormat,
)
from vantage.errors import VantageError
from vantage.fileio import atomic_dir


@dataclass(frozen=True)
class _StateGroup:
    """One vector feature assembled from several low-dim obs keys."""

    feature: str
    keys: tuple[tuple[str, int], ...]

    @property
    def names(self) -> list[str]:
        return [f"{key}.{i}" for key, width in self.keys for i in range(width)]


def _state_groups(obs: h5py.Group) -> list[_StateGroup]:
    low_dim = [(k, int(obs[k].shape[1])) for k in obs if obs[k].ndim == 2 and k != CAMERA_KEY]  # the pose: below
    robot = tuple(item for item in low_dim if item[0].startswith("robot"))
    rest = tuple(item for item in low_dim if not item[0].startswith("robot"))
    groups = [_StateGroup("observation.state", robot), _StateGroup("observation.environment_state", rest)]
    return [g for g in groups if g.keys]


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
        cameras = [demo_camera(f, n, source) for n in names] if camera_key else []
        known = all(c is not None for c in cameras) and bool(cameras)
        if known:  # the camera that drew every frame, as LeRobot users keep extrinsics: a per-frame feature
            moving = per_step_poses(source)  # a moving camera's pose at each frame; else the demo's one camera
            poses = [moving.get(name, np.tile(pose_vector(c.pose.pos, c.pose.quat_wxyz), (n, 1)))
                     for name, c, n in zip(names, cameras, lengths, strict=True)]  # fmt: skip
            add_vector(CAMERA_POSE_FEATURE, poses, list(POSE_NAMES))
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
                if known:  # the intrinsics beside the frames (one vertical field of view for the file)
                    shape["info"] = {**shape.get("info", {}), "camera.fovy_deg": cameras[0].fovy_deg,
                                     "camera.pose_feature": CAMERA_POSE_FEATURE}  # fmt: skip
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
