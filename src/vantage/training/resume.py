"""Where a training run stands, saved as it goes (at most a minute old) and restored after a stop: the
random streams, the loader's place in its pass, the losses; the same run started again goes on from
there and ends with the same weights as one that never stopped."""

from __future__ import annotations

import contextlib
import random
import shutil
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.data import DataLoader

from vantage.fileio import (
    atomic_path,
    work_folder,
)
from vantage.policies.base import Policy
from vantage.safe_files import load_state, save_state
from vantage.training.checkpoints import TENSORBOARD

RESUME_STATE = "resume.pt"


#: seconds of training between two saved resume states (each after a step, wherever it falls in a pass)
RESUME_EVERY_S = 60.0


def training_state(
    policy: Policy, pass_start: torch.Tensor, into_pass: int, step: int, losses: list[float], seconds: float
) -> dict[str, Any]:
    """Everything a run needs to go on from ``step`` exactly as if it had not stopped: weights,
    optimizers (and the family's schedules), every random stream, and where it stands in its pass
    over the data (the loader's generator as the pass began, and the batches trained on since)."""
    return {
        "step": step,
        "losses": losses,
        "seconds": seconds,
        "policy": policy.state_dict(),
        "training": policy.training_state(),
        "loader": pass_start,
        "into_pass": into_pass,
        "random": random_streams(),
    }


def random_streams() -> dict[str, Any]:
    """The global random streams a training step may draw from (torch's, NumPy's, Python's)."""
    return {"torch": torch.get_rng_state(), "numpy": np.random.get_state(), "python": random.getstate()}


def saved_streams(saved: dict[str, Any]) -> dict[str, Any]:
    """The random streams of a saved state (one saved before states could stand inside a pass kept
    them at its top level)."""
    return saved["random"] if "random" in saved else {k: saved[k] for k in ("torch", "numpy", "python")}


def set_random_streams(streams: dict[str, Any]) -> None:
    torch.set_rng_state(streams["torch"])
    np.random.set_state(streams["numpy"])
    random.setstate(streams["python"])


def skip_batches(batches: Iterator[Any], count: int) -> None:
    """Advance a loader's iterator past ``count`` batches, decoding as few as it can.

    In this process (``num_workers == 0``) only the sampler's indices are drawn, through the iterator's
    ``_next_index`` (torch has no public way to skip); with worker processes, whose indices are handed
    out ahead, the batches are loaded and dropped.
    """
    next_index = getattr(batches, "_next_index", None)
    in_process = getattr(batches, "_num_workers", 1) == 0 and callable(next_index)
    for _ in range(count):
        next_index() if in_process else next(batches)


def restore_training(policy: Policy, loader: DataLoader, saved: dict[str, Any]) -> tuple[int, list[float], float, int]:
    """Put back what :func:`training_state` saved; returns (step, losses, seconds trained so far,
    batches of the current pass already trained on). The caller puts the random streams back once more
    after :func:`skip_batches`, for a state saved inside a pass, so that skipping cannot move them."""
    policy.load_state_dict(saved["policy"])
    policy.load_training_state(saved["training"])  # after the weights: a family may reset its EMA there
    loader.generator.set_state(saved["loader"])
    set_random_streams(saved_streams(saved))
    return int(saved["step"]), list(saved["losses"]), float(saved["seconds"]), int(saved.get("into_pass", 0))


class ResumePoint:
    """The folder beside a checkpoint's ``out`` where its training run keeps what it has done so far:
    the training curves and the state to go on from.

    A state may be saved after any step: it holds the loader's generator as the current pass began and
    how many of that pass's batches were trained on, so a run that goes on draws the pass's order again,
    skips those batches and ends with the same weights as one that never stopped. The state is written
    at most every ``every_s`` seconds of training, under a temporary name and renamed.
    """

    def __init__(self, folder: Path, key: str, every_s: float) -> None:
        self.folder, self.key, self.every_s = folder, key, every_s
        self._last = time.perf_counter()

    @property
    def curves(self) -> Path:
        return self.folder / TENSORBOARD

    @property
    def state_path(self) -> Path:
        return self.folder / RESUME_STATE

    def due(self) -> bool:
        return time.perf_counter() - self._last >= self.every_s

    def load(self) -> dict[str, Any] | None:
        """The saved state of this very run, or None (nothing saved, or a file cut short); with None,
        the curves a stopped attempt left are cleared, since the run starts again from step 0."""
        saved = None
        if self.state_path.is_file():
            with contextlib.suppress(Exception):  # truncated, foreign or not plain data: many errors, all "start over"
                saved = load_state(self.state_path)
        if isinstance(saved, dict) and saved.get("key") == self.key:
            return saved
        shutil.rmtree(self.curves, ignore_errors=True)
        return None

    def save(self, state: dict[str, Any]) -> None:
        with atomic_path(self.state_path) as tmp:
            save_state({**state, "key": self.key}, tmp)
        self._last = time.perf_counter()


@contextlib.contextmanager
def resumable(out: Path, key: str) -> Iterator[ResumePoint]:
    """The :class:`ResumePoint` of the run ``key`` that writes ``out``, in its :func:`work_folder`.

    It is kept when training stops early (an error, a kill) after saving a pass, so that the same run
    started again goes on from there. After the checkpoint is written (:func:`write_checkpoint` moves
    the curves into it) it is removed.
    """
    with work_folder(out, key, keep=lambda folder: (folder / RESUME_STATE).is_file()) as folder:
        yield ResumePoint(folder, key, RESUME_EVERY_S)
