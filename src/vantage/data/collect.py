"""Collect scripted demonstrations in parallel: `vantage demos`.

Episode i of a collection with seed s starts from the scene of seed ``s * 100_000 + i``, so
the result is the same for any number of workers, and collections with different seeds
do not share scenes. Every worker builds its environment once (with the collection seed, so
every demo shares one model) and records many episodes in it.

Each finished episode is kept in the output's work folder (:mod:`vantage.spool`) until the file is
written, so a collection stopped by a kill or Ctrl-C, started again with the same task and seed,
records only the episodes it had not finished.
"""

from __future__ import annotations

import os
from functools import partial
from pathlib import Path

from vantage.data.demos import Episode, record_episode, write_demos
from vantage.data.hdf5 import FORMAT_VERSION
from vantage.errors import SettingError
from vantage.execution import map_ordered
from vantage.fileio import json_digest
from vantage.sim.tasks import get_task
from vantage.spool import spooled

SEED_STRIDE = 100_000


def collection_key(task: str, seed: int, action_noise: float = 0.0) -> str:
    """What an episode of a collection depends on besides its index: the key of its kept episodes."""
    import robosuite

    noise = {"action_noise": action_noise} if action_noise > 0 else {}  # keys from before noise stay
    return json_digest(
        {"what": "demos", "task": task, "seed": seed, "stride": SEED_STRIDE, "format": FORMAT_VERSION,
         "robosuite": robosuite.__version__, **noise},
        16,
    )  # fmt: skip


def episode_seed(seed: int, index: int) -> int:
    """The scene seed of episode ``index`` of a collection seeded ``seed``."""
    return seed * SEED_STRIDE + index


class _Collector:
    """One simulator and the task's expert, reused for every episode a process records."""

    def __init__(self, task: str, seed: int, action_noise: float = 0.0) -> None:
        from vantage.sim.env import ViewpointEnv
        from vantage.sim.experts import make_expert

        self.env = ViewpointEnv(task, seed=seed, images=False)
        self.expert = make_expert(task, self.env)
        self.seed = seed
        self.action_noise = action_noise

    def record(self, index: int) -> Episode:
        return record_episode(self.env, self.expert, episode_seed(self.seed, index), action_noise=self.action_noise)

    def close(self) -> None:
        self.env.close()


def collect_demos(
    task_name: str,
    episodes: int,
    seed: int,
    out: str | os.PathLike[str],
    *,
    workers: int = 1,
    progress: bool = True,
    action_noise: float = 0.0,
) -> tuple[Path, int, int]:
    """Record ``episodes`` expert episodes, keep the successful ones; returns (path, attempted, kept).

    ``action_noise`` σ > 0 records them with DART's noise injection (:func:`~vantage.data.demos.record_episode`).
    """
    task = get_task(task_name)
    if episodes < 1:
        raise SettingError("episodes", episodes, "give at least 1")
    if workers < 1:
        raise SettingError("workers", workers, "give at least 1")
    if seed < 0:
        raise SettingError("seed", seed, "give a non-negative seed")
    if not 0 <= action_noise <= 1:
        raise SettingError("action_noise", action_noise, "give a σ between 0 and 1 (actions span [-1, 1])")
    with spooled(out, collection_key(task.name, seed, action_noise), types=(Episode,)) as spool:
        ordered = map_ordered(
            _Collector.record,
            range(episodes),
            partial(_Collector, task.name, seed, action_noise),
            workers=workers,
            desc=f"demos {task.name}",
            unit="ep",
            progress=progress,
            postfix=lambda done: {"kept": sum(ep.success for ep in done)},
            spool=spool,
        )
        path = write_demos(out, task, ordered, attempted=episodes, seed=seed, action_noise=action_noise)
    return path, episodes, sum(ep.success for ep in ordered)
