"""A LeRobot v3.0 folder written by hand, as a lab's recorder would (not by Vantage's exporter).

It follows LeRobot's own layout: float32 list columns, tasks as the pandas index, one MP4 per camera
with the episodes back to back, no simulator states and no ``vantage`` metadata. The tests use it as
data recorded on a rig, with frames taken from project-written datasets.
"""

from __future__ import annotations

import json
from fractions import Fraction
from pathlib import Path

import av
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

FPS = 20


def _video(path: Path, frames: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with av.open(str(path), "w") as container:
        stream = container.add_stream("libx264", rate=FPS)
        stream.height, stream.width = frames.shape[1:3]
        stream.pix_fmt = "yuv420p"
        stream.time_base = Fraction(1, FPS)
        stream.options = {"crf": "5"}
        for i, frame in enumerate(frames):
            picture = av.VideoFrame.from_ndarray(frame, format="rgb24")
            picture.pts = i
            container.mux(stream.encode(picture))
        container.mux(stream.encode())


def write_rig_folder(root: Path, episodes: list[dict[str, np.ndarray]], task: str = "pick up the cube") -> Path:
    """``episodes``: dicts of ``front`` and ``wrist`` frames (T, H, W, 3), ``state`` (T, d), ``action``
    (T, a) and ``effort`` (T, 2), an extra key Vantage does not read."""
    lengths = [len(e["action"]) for e in episodes]
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(int)
    total = int(sum(lengths))
    cameras = ("front", "wrist")
    for camera in cameras:
        frames = np.concatenate([e[camera] for e in episodes])
        _video(root / f"videos/observation.images.{camera}/chunk-000/file-000.mp4", frames)

    def vector(key: str) -> pa.Array:
        values = np.concatenate([e[key] for e in episodes]).astype(np.float32)
        return pa.array(list(values), type=pa.list_(pa.float32()))

    frame_index = np.concatenate([np.arange(n) for n in lengths])
    table = pa.table(
        {
            "observation.state": vector("state"),
            "observation.effort": vector("effort"),
            "action": vector("action"),
            "timestamp": pa.array((frame_index / FPS).astype(np.float32)),
            "frame_index": pa.array(frame_index),
            "episode_index": pa.array(np.repeat(np.arange(len(episodes)), lengths)),
            "index": pa.array(np.arange(total)),
            "task_index": pa.array(np.zeros(total, dtype=np.int64)),
        }
    )
    (root / "data/chunk-000").mkdir(parents=True)
    pq.write_table(table, root / "data/chunk-000/file-000.parquet")
    rows = {
        "episode_index": list(range(len(episodes))),
        "tasks": [[task]] * len(episodes),
        "length": lengths,
        "data/chunk_index": [0] * len(episodes),
        "data/file_index": [0] * len(episodes),
        "dataset_from_index": starts.tolist(),
        "dataset_to_index": (starts + lengths).tolist(),
        "meta/episodes/chunk_index": [0] * len(episodes),
        "meta/episodes/file_index": [0] * len(episodes),
    }
    for camera in cameras:
        key = f"observation.images.{camera}"
        rows[f"videos/{key}/chunk_index"] = [0] * len(episodes)
        rows[f"videos/{key}/file_index"] = [0] * len(episodes)
        rows[f"videos/{key}/from_timestamp"] = (starts / FPS).tolist()
        rows[f"videos/{key}/to_timestamp"] = ((starts + lengths) / FPS).tolist()
    (root / "meta/episodes/chunk-000").mkdir(parents=True)
    pq.write_table(pa.table(rows), root / "meta/episodes/chunk-000/file-000.parquet")
    tasks = pa.table({"task_index": pa.array([0]), "__index_level_0__": pa.array([task])})
    pq.write_table(tasks, root / "meta/tasks.parquet")

    def camera_feature(frames: np.ndarray) -> dict:
        h, w = frames.shape[1:3]
        return {"dtype": "video", "shape": [h, w, 3], "names": ["height", "width", "channels"],
                "info": {"video.fps": FPS, "video.codec": "h264", "video.pix_fmt": "yuv420p"}}  # fmt: skip

    d, a = episodes[0]["state"].shape[1], episodes[0]["action"].shape[1]
    features = {
        **{f"observation.images.{c}": camera_feature(episodes[0][c]) for c in cameras},
        "observation.state": {"dtype": "float32", "shape": [d], "names": [f"joint_{i}" for i in range(d)]},
        "observation.effort": {"dtype": "float32", "shape": [2], "names": None},
        "action": {"dtype": "float32", "shape": [a], "names": None},
        "timestamp": {"dtype": "float32", "shape": [1], "names": None},
        "frame_index": {"dtype": "int64", "shape": [1], "names": None},
        "episode_index": {"dtype": "int64", "shape": [1], "names": None},
        "index": {"dtype": "int64", "shape": [1], "names": None},
        "task_index": {"dtype": "int64", "shape": [1], "names": None},
    }
    info = {
        "codebase_version": "v3.0",
        "robot_type": "so101",
        "total_episodes": len(episodes),
        "total_frames": total,
        "total_tasks": 1,
        "chunks_size": 1000,
        "fps": FPS,
        "splits": {"train": f"0:{len(episodes)}"},
        "data_path": "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet",
        "video_path": "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4",
        "features": features,
    }
    (root / "meta/info.json").write_text(json.dumps(info))
    return root


def rig_episodes_from(dataset: Path, pad: int = 8) -> list[dict[str, np.ndarray]]:
    """Episodes of a project-written dataset as a rig would record them: the ``front`` camera's frames
    padded ``pad`` px left and right (not square), the ``wrist`` camera upside down, the robot state
    as one float32 vector, and an extra ``effort`` key."""
    import h5py

    from vantage.data.hdf5 import demo_names

    episodes = []
    with h5py.File(dataset, "r") as f:
        for name in demo_names(f):
            demo = f["data"][name]
            images = demo["obs/agentview_image"][()]
            state = np.concatenate([demo["obs"][k][()] for k in ("robot0_eef_pos", "robot0_eef_quat",
                                                                   "robot0_gripper_qpos")], axis=1)  # fmt: skip
            episodes.append(
                {
                    "front": np.pad(images, ((0, 0), (0, 0), (pad, pad), (0, 0))),
                    "wrist": images[:, ::-1].copy(),
                    "state": state,
                    "action": demo["actions"][()],
                    "effort": np.ones((len(state), 2)),
                }
            )
    return episodes
