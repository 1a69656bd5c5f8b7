"""robomimic-format HDF5: the layout, opening with clear errors, validation and a summary.

Layout (robomimic 0.3 "v1.5" datasets)::

    data/                 attrs: total (steps over all demos), env_args (JSON: env_name, type, env_kwargs)
      demo_0/             attrs: num_samples, model_file (the MJCF XML the demo was recorded in)
        states            (T, D)  flattened MuJoCo state before each action
        actions           (T, 7)
        rewards, dones    (T,)
        obs/<key>         (T, ...) low-dim keys, and agentview_image (T, H, W, 3) uint8 once rendered
    mask/train, mask/valid   demo names (bytes)

Vantage adds ``vantage_*`` attributes (task, view, counts, provenance); robomimic ignores them.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from vantage.errors import VantageError
from vantage.fileio import is_write_failure

IMAGE_KEY = "agentview_image"
LOW_DIM_KEYS = ("robot0_eef_pos", "robot0_eef_quat", "robot0_gripper_qpos", "object")
DEMO_KEYS = ("states", "actions", "rewards", "dones")
ROBOSUITE_ENV_TYPE = 1  # robomimic's EnvType.ROBOSUITE_TYPE
FORMAT_VERSION = 1
#: images are deflate-compressed, one frame a chunk. Not LZF: h5py's bundled LZF leaves its hash table
#: uninitialized (liblzf's ``INIT_HTAB 0``), so the same frames can compress to different bytes from one
#: write to the next, and a dataset's bytes key every training made from it. Deflate writes the same bytes
#: for the same frames; at level 4 it costs about 0.3 ms a frame more than LZF here and the files are
#: about a third smaller.
IMAGE_COMPRESSION = {"compression": "gzip", "compression_opts": 4}


@contextmanager
def open_dataset(path: str | os.PathLike[str], mode: str = "r") -> Iterator[h5py.File]:
    """Open an HDF5 dataset, turning a missing, truncated or corrupt file into a one-line error."""
    path = Path(path)
    if mode == "r" and not path.is_file():
        raise VantageError(f"{path}: no such file: check the path")
    try:
        handle = h5py.File(path, mode)
    except OSError as exc:
        raise VantageError(f"{path}: not a readable HDF5 file (truncated or corrupt?): {_short(exc)}") from None
    try:
        yield handle
    except (KeyError, OSError) as exc:
        if is_write_failure(exc):  # a file written meanwhile ran out of space: not this dataset's fault
            raise
        raise VantageError(f"{path}: unreadable content ({_short(exc)}): regenerate or re-download it") from None
    finally:
        handle.close()


def write_images(obs: h5py.Group, images: np.ndarray) -> None:
    """Store a demo's camera frames (T, H, W, 3) uint8 as ``obs/agentview_image``, replacing any already there."""
    if IMAGE_KEY in obs:
        del obs[IMAGE_KEY]
    obs.create_dataset(IMAGE_KEY, data=images, chunks=(1, *images.shape[1:]), **IMAGE_COMPRESSION)


def _short(exc: BaseException) -> str:
    return str(exc).splitlines()[0][:160] if str(exc) else type(exc).__name__


def demo_names(f: h5py.File) -> list[str]:
    """Demo group names in numeric order (demo_2 before demo_10)."""
    names = list(f["data"].keys())
    return sorted(names, key=lambda n: (len(n), n))


def env_args(f: h5py.File) -> dict[str, Any]:
    return json.loads(f["data"].attrs["env_args"])


def low_dim_keys_of(f: h5py.File) -> tuple[str, ...] | None:
    """The low-dim observation keys an import recorded for policies to read (``vantage_low_dim_keys``:
    a real robot's state vector, say), or None: then the policies' own robosuite keys."""
    declared = f["data"].attrs.get("vantage_low_dim_keys")
    return tuple(json.loads(declared)) if declared is not None else None


def render_profile_of(f: h5py.File) -> str:
    """The render profile of a file's images: ``full`` (robosuite's meshes) unless Vantage recorded
    another when it rendered them; imported robomimic datasets are robosuite's own rendering."""
    return str(f["data"].attrs.get("vantage_render_profile", "full"))


@dataclass
class DatasetInfo:
    """What `vantage dataset info` prints."""

    path: str
    task: str
    demos: int
    steps: int
    obs: dict[str, tuple[int, ...]]
    views: list[list[float]]
    masks: dict[str, int]
    attempted: int | None = None
    kept: int | None = None
    robosuite_version: str | None = None
    scenery: dict[str, Any] | None = None  # a randomized scenery's record; None: robosuite's fixed arena

    def as_dict(self) -> dict[str, Any]:
        return {
            "path": self.path,
            "task": self.task,
            "demos": self.demos,
            "steps": self.steps,
            "obs": {k: list(v) for k, v in self.obs.items()},
            "views": self.views,
            "masks": self.masks,
            "attempted": self.attempted,
            "kept": self.kept,
            "robosuite_version": self.robosuite_version,
            "scenery": self.scenery,
        }


def validate(
    f: h5py.File, path: str | os.PathLike[str], *, task: str | None = None, image: bool = False, states: bool = True
) -> None:
    """Check the robomimic layout; raise a one-line VantageError naming the file and the problem.

    ``states=False`` accepts demos without simulator states and model XML (data recorded on a real
    robot): enough to train and fine-tune on, not to re-render or replay.
    """
    if "data" not in f:
        raise VantageError(f"{path}: no 'data' group: not a robomimic dataset")
    data = f["data"]
    if "env_args" not in data.attrs:
        raise VantageError(f"{path}: 'data' has no env_args attribute: not a robomimic dataset")
    try:
        meta = env_args(f)
        name = meta["env_name"]
    except (ValueError, KeyError, TypeError):
        raise VantageError(f"{path}: env_args is not JSON with an env_name: the metadata is damaged") from None
    if task is not None and name != task:
        raise VantageError(f"{path}: a dataset of task {name}, not {task}: use a {task} dataset")
    names = demo_names(f)
    if not names:
        raise VantageError(f"{path}: 'data' holds no demos")
    for demo in names:
        group = data[demo]
        if "actions" not in group:
            raise VantageError(f"{path}: data/{demo} has no 'actions': the file is incomplete")
        length = group["actions"].shape[0]
        if states and "states" not in group:
            raise VantageError(
                f"{path}: data/{demo} has no 'states': this needs simulator states, which data recorded on a "
                "real robot does not have (training and fine-tuning do not need them)"
            )
        if "states" in group and group["states"].shape[0] != length:
            raise VantageError(f"{path}: data/{demo} has {group['states'].shape[0]} states for {length} actions")
        if states and "model_file" not in group.attrs:
            raise VantageError(f"{path}: data/{demo} has no model_file attribute: states cannot be re-rendered")
        if image and IMAGE_KEY not in group.get("obs", {}):
            raise VantageError(f"{path}: data/{demo} has no obs/{IMAGE_KEY}: render it first with `vantage render`")


def info(path: str | os.PathLike[str]) -> DatasetInfo:
    """A summary of a dataset: task, demos, steps, observation keys and shapes, views."""
    with open_dataset(path) as f:
        return info_of(f, path)


def info_of(f: h5py.File, path: str | os.PathLike[str]) -> DatasetInfo:
    """:func:`info` of a file already open (validated first: a malformed one is one line)."""
    validate(f, path, states=False)
    data = f["data"]
    names = demo_names(f)
    first = data[names[0]]
    attempted = data.attrs.get("vantage_attempted")
    kept = data.attrs.get("vantage_kept")
    return DatasetInfo(
        path=str(path),
        task=env_args(f)["env_name"],
        demos=len(names),
        steps=int(sum(data[n]["actions"].shape[0] for n in names)),
        obs={key: tuple(first["obs"][key].shape[1:]) for key in first.get("obs", {})},
        views=json.loads(data.attrs.get("vantage_views", "[]")),
        masks={key: len(f["mask"][key]) for key in f.get("mask", {})},
        attempted=None if attempted is None else int(attempted),
        kept=None if kept is None else int(kept),
        robosuite_version=env_args(f).get("env_version"),
        scenery=json.loads(data.attrs["vantage_scenery"]) if "vantage_scenery" in data.attrs else None,
    )


def write_masks(f: h5py.File, splits: dict[str, list[str]]) -> None:
    """Write ``mask/<name>`` lists of demo names (robomimic's filter keys)."""
    group = f.require_group("mask")
    for name, demos in splits.items():
        if name in group:
            del group[name]
        group.create_dataset(name, data=np.array([d.encode() for d in demos], dtype="S"))


def train_valid_split(names: list[str], valid_fraction: float, seed: int) -> dict[str, list[str]]:
    """A seeded split; every demo lands in exactly one of train / valid (valid empty for one demo)."""
    order = np.random.default_rng(seed).permutation(len(names))
    n_valid = round(valid_fraction * len(names)) if len(names) > 1 else 0
    valid = sorted((names[i] for i in order[:n_valid]), key=lambda n: (len(n), n))
    train = [n for n in names if n not in set(valid)]
    return {"train": train, "valid": valid}


def read_mask(f: h5py.File, name: str) -> list[str]:
    if "mask" not in f or name not in f["mask"]:
        return []
    return [x.decode() if isinstance(x, bytes) else str(x) for x in f["mask"][name][()]]
