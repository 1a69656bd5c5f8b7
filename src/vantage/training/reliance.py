"""How much a trained policy's actions depend on each of its inputs, measured without a rollout.

On frames drawn from a dataset, each input in turn is swapped for another frame's (the frames rolled by
one), and the actions' mean move is set against their spread over the frames (mean distance from their
mean action). A ratio near 0 says the policy ignores that input: for the image, its visual encoder is
dead (every image feature constant, as a ReLU encoder whose units all died in training gives) and the
policy acts on the robot's state alone, camera-blind in a way no camera plan can help; for the camera
pose of a camera-aware policy, it learnt not to use its camera. Family-agnostic: it reads only
:meth:`~vantage.policies.base.Policy.act_batch`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import torch

from vantage.cameras import CAMERA_KEY
from vantage.data.hdf5 import demo_names, open_dataset, validate
from vantage.errors import VantageError
from vantage.policies.base import Policy

if TYPE_CHECKING:
    from vantage.training.checkpoints import Checkpoint

#: below this share of the actions' spread an input is taken as ignored
IGNORED_BELOW = 1e-3


@dataclass(frozen=True)
class Reliance:
    """The actions' mean move when one input is another frame's (``shift``) and their spread (``spread``)."""

    key: str
    shift: float
    spread: float

    @property
    def ratio(self) -> float:
        return self.shift / self.spread if self.spread > 0 else 0.0

    @property
    def ignored(self) -> bool:
        return self.ratio < IGNORED_BELOW

    def as_dict(self) -> dict[str, float | str]:
        return {"key": self.key, "shift": self.shift, "spread": self.spread, "ratio": self.ratio}


def dataset_frames(policy: Policy, path: str | os.PathLike[str], frames: int, seed: int = 0) -> dict[str, np.ndarray]:
    """``frames`` observations (the policy's keys, stacked) drawn from random steps of random demos of a
    robomimic-format file, seeded; a camera-aware policy's ``camera_pose`` from the file's camera records."""
    if frames < 2:
        raise VantageError(f"frames={frames}: give at least 2 (each input is swapped for another frame's)")
    keys = policy.spec.file_keys
    poses = None
    if CAMERA_KEY in policy.spec.obs_keys:
        from vantage.policies.camera_input import dataset_camera_poses

        poses, _ = dataset_camera_poses(path)
    rng = np.random.default_rng(seed)
    rows: list[dict[str, np.ndarray]] = []
    with open_dataset(path) as f:
        validate(f, path, states=False)
        demos = demo_names(f)
        for _ in range(frames):
            demo = demos[int(rng.integers(len(demos)))]
            obs = f[f"data/{demo}/obs"]
            missing = [k for k in keys if k not in obs]
            if missing:
                raise VantageError(f"{path}: demos have no {missing[0]!r}, which the policy reads: give its data")
            step = int(rng.integers(obs[keys[0]].shape[0]))
            row = {k: np.asarray(obs[k][step]) for k in keys}
            if poses is not None:
                pose = poses[demo]
                row[CAMERA_KEY] = np.asarray(pose if pose.ndim == 1 else pose[step], dtype=np.float32)
            rows.append(row)
    return {k: np.stack([row[k] for row in rows]) for k in rows[0]}


def _actions(policy: Policy, obs: dict[str, np.ndarray]) -> np.ndarray:
    """Each frame's action from a fresh episode, torch seeded alike (a sampling policy draws the same)."""
    torch.manual_seed(0)
    policy.reset(len(next(iter(obs.values()))))
    return np.asarray(policy.act_batch(obs), dtype=np.float64)


def input_reliance(policy: Policy, frames: dict[str, np.ndarray], key: str) -> Reliance:
    """How far the actions move when ``key`` is the next frame's, against their spread over the frames."""
    if key not in frames:
        raise VantageError(f"the policy reads no {key!r}: give one of {', '.join(frames)}")
    own = _actions(policy, frames)
    swapped = _actions(policy, {**frames, key: np.roll(frames[key], 1, axis=0)})
    shift = float(np.linalg.norm(own - swapped, axis=1).mean())
    spread = float(np.linalg.norm(own - own.mean(axis=0), axis=1).mean())
    return Reliance(key, shift, spread)


def reliance_of(policy: Policy, path: str | os.PathLike[str], frames: int = 64, seed: int = 0) -> list[Reliance]:
    """The reliance on the image, and on the camera pose for a camera-aware policy whose frames come from
    more than one camera (swapping one camera for the same one would move nothing), on ``path``'s frames."""
    obs = dataset_frames(policy, path, frames, seed)
    several = CAMERA_KEY in obs and len(np.unique(obs[CAMERA_KEY], axis=0)) > 1
    keys = [policy.spec.image_key, *([CAMERA_KEY] if several else [])]
    return [input_reliance(policy, obs, key) for key in keys]


#: frames a training run's reliance is measured on (a second or two of acting)
CHECK_FRAMES = 32


def reliance_record(policy: Policy, path: str | os.PathLike[str]) -> dict[str, dict[str, float | str]]:
    """What a checkpoint records of its reliance on its inputs, on frames of its first dataset (D0); torch's
    random state is left as it was (the measurement seeds it)."""
    with torch.random.fork_rng(devices=[]):
        return {r.key: r.as_dict() for r in reliance_of(policy, path, CHECK_FRAMES)}


def warn_if_image_blind(checkpoint: Checkpoint) -> None:
    """Print :func:`image_blind_warning`'s line on stderr, if it has one."""
    import sys

    if warning := image_blind_warning(checkpoint):
        print(warning, file=sys.stderr)


def image_blind_warning(checkpoint: Checkpoint) -> str | None:
    """One line when a checkpoint's actions do not depend on its image (its visual encoder dead); None
    otherwise, or when it was not measured (checkpoints written before it was)."""
    image = checkpoint.meta.get("spec", {}).get("image_key", "agentview_image")
    measured = checkpoint.meta.get("reliance", {}).get(image)
    if measured is None or measured["ratio"] >= IGNORED_BELOW:
        return None
    return (
        f"warning: {checkpoint.path}: its actions do not depend on its image (they move {measured['ratio']:.4f} of "
        "their spread when the image is another frame's): its image encoder is dead and it acts on the robot's "
        "state alone; train again with a lower learning_rate or another seed"
    )
