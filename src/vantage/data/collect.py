"""Collect scripted demonstrations in parallel: `vantage demos`.

Episode i of a collection with seed s starts from the scene of seed ``s * 100_000 + i``, so
the result is the same for any number of workers, and collections with different seeds
do not share scenes. Every worker builds its environment once (with the collection seed, so
every demo shares one model) and records many episodes in it.
"""

from __future__ import annotations

import os
from functools import partial
from pathlib import Path

from vantage.data.demos import Episode, record_episode, write_demos
from vantage.errors import VantageError
from vantage.execution import map_ordered
from vantage.sim.tasks import get_task

SEED_STRIDE = 100_000


def episode_seed(seed: int, index: int) -> int:
    """The scene seed of episode ``index`` of a collection seeded ``seed``."""
    return seed * SEED_STRIDE + index


class _Collector:
    """One simulator and the task's expert, reused for every episode a process records."""

    def __init__(self, task: str, seed: int) -> None:
        from vantage.sim.env import ViewpointEnv
        from vantage.sim.experts import make_expert

        self.env = ViewpointEnv(task, seed=seed, images=False)
        self.expert = make_expert(task, self.env)
        self.seed = seed

    def record(self, index: int) -> Episode:
        return record_episode(self.env, self.expert, episode_seed(self.seed, index))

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
) -> tuple[Path, int, int]:
    """Record ``episodes`` expert episodes, keep the successful ones; returns (path, attempted, kept)."""
    task = get_task(task_name)
    if episodes < 1:
        raise VantageError(f"--episodes {episodes}: give at least 1")
    if workers < 1:
        raise VantageError(f"--workers {workers}: give at least 1")
    if seed < 0:
        raise VantageError(f"--seed {seed}: give a non-negative seed")
    ordered = map_ordered(
        _Collector.record,
        range(episodes),
        partial(_Collector, task.name, seed),
        workers=workers,
        desc=f"demos {task.name}",
        unit="ep",
        progress=progress,
        postfix=lambda done: {"kept": sum(ep.success for ep in done)},
    )
    path = write_demos(out, task, ordered, attempted=episodes, seed=seed)
    return path, episodes, sum(ep.success for ep in ordered)
