"""The LeRobot v3.0 folder as Vantage reads and writes it: its paths, the per-frame index features, the
camera feature's prefix, how a robot's low-dim keys group into ``observation.state``."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Literal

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
#: the per-frame pose of the camera that drew the frame (world frame, MuJoCo convention), and its entries
CAMERA_POSE_FEATURE = "observation.camera_pose"
POSE_NAMES = ("x", "y", "z", "qw", "qx", "qy", "qz")


VIDEO_CODEC = "libx264"  # H.264, yuv420p: what every player and LeRobot's decoders read


DEFAULT_CRF = 10  # H.264 quality (0 best, 51 worst); docs/benchmarks/rendering-and-data.md measures the loss


ImageFormat = Literal["video", "png"]


def is_lerobot_folder(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is a folder with LeRobot metadata (``meta/info.json``)."""
    return (Path(path) / "meta" / "info.json").is_file()
