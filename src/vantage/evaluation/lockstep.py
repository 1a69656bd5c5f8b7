"""N environments per worker in lockstep: rollouts cut into fixed chunks, the policy acting once per step
on the batch of the environments' observations, a finished rollout handing its slot to the next."""

from __future__ import annotations

import collections
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from vantage.errors import VantageError
from vantage.evaluation.protocol import EvaluationProtocol, Videos
from vantage.evaluation.scenes import Camera, scene_seed
from vantage.evaluation.sources import PolicySource
from vantage.viewpoints import Viewpoint

if TYPE_CHECKING:
    pass


@dataclass(frozen=True)
class Rollout:
    """One rollout's job: which camera (by index), which rollout number."""

    camera_index: int
    rollout: int


@dataclass
class RolloutResult:
    camera_index: int
    rollout: int
    success: bool
    steps: int
    executed: list[float] | None  # the noisy view actually used, if any
    seconds: dict[str, float] = field(default_factory=dict)


#: a worker takes this many rollouts per environment slot at a time: enough that the last, longest
#: rollouts of a chunk leave few slots idle, few enough that two workers share short evaluations
ROLLOUTS_PER_SLOT = 4


def rollout_chunks(jobs: Sequence[Rollout], envs: int) -> list[list[Rollout]]:
    """The jobs cut, in order, into chunks of ``ROLLOUTS_PER_SLOT × envs`` (the last may be shorter)."""
    size = ROLLOUTS_PER_SLOT * envs
    return [list(jobs[i : i + size]) for i in range(0, len(jobs), size)]


class _SlotActors:
    """The actors of ``len(envs)`` side-by-side rollouts: one policy acting on the batch (a slot per
    environment), or, for actors that act alone (the scripted experts), one actor per environment."""

    def __init__(self, source: PolicySource, envs: Sequence[Any]) -> None:
        first = source.build(envs[0])
        self.policy = first if callable(getattr(first, "act_batch", None)) else None
        if self.policy is not None:
            keys = self.policy.spec.obs_keys
            missing = [k for k in keys if k not in envs[0].observation_keys]
            if missing:
                raise VantageError(
                    f"the policy reads observation {missing[0]!r}, which the simulator does not give: it was "
                    "trained on data recorded outside it (a real robot's state?): evaluate it where that data came from"
                )
            self.policy.reset(len(envs))
        else:
            self.alone = [first, *(source.build(env) for env in envs[1:])]

    def start(self, slot: int) -> None:
        """A new episode in ``slot`` (torch already seeded with its scene seed)."""
        if self.policy is not None:
            self.policy.reset_slot(slot)
        else:
            self.alone[slot].reset()

    def act(self, observations: Sequence[dict[str, np.ndarray]], slots: Sequence[int]) -> Sequence[np.ndarray]:
        if self.policy is None:
            return [self.alone[slot].act(obs) for obs, slot in zip(observations, slots, strict=True)]
        stacked = {k: np.stack([obs[k] for obs in observations]) for k in self.policy.spec.obs_keys}
        return self.policy.act_batch(stacked, slots)


@dataclass
class _Live:
    """A rollout in progress in one slot."""

    job: Rollout
    obs: dict[str, np.ndarray]
    executed: list[float] | None
    frames: list[np.ndarray] | None
    steps: int = 0
    policy_seconds: float = 0.0
    step_seconds: float = 0.0


class LockstepEvaluator:
    """``envs`` environments and one policy, reused for every rollout a process runs."""

    def __init__(
        self,
        source: PolicySource,
        cameras: Sequence[Camera],
        protocol: EvaluationProtocol,
        envs: int,
        profile: str,
        videos: Videos | None = None,
    ) -> None:
        from vantage.sim.env import ViewpointEnv

        self.cameras = list(cameras)
        self.protocol, self.videos = protocol, videos
        self.envs = [
            ViewpointEnv(
                protocol.task,
                seed=protocol.seed,
                image_size=protocol.image_size,
                profile=profile,
                control=protocol.control,
                culling=protocol.control == "lean",  # robosuite's: the old path, every geom drawn
                scenery=protocol.scenery,
            )
            for _ in range(envs)
        ]
        for env in self.envs[1:]:  # one task and seed: one renderer draws them all
            env.share_renderer(self.envs[0])
        self.actors = _SlotActors(source, self.envs)
        if protocol.control == "lean" and self.actors.policy is not None:
            for env in self.envs:  # robosuite would compute the others at every step for nothing
                env.keep_observations(self.actors.policy.spec.file_keys)

    def _start(self, slot: int, job: Rollout) -> _Live:
        import torch

        camera = self.cameras[job.camera_index]
        scenes, noise = self.protocol.scenes, self.protocol.noise
        seed = scene_seed(self.protocol.seed, job.rollout, camera, scenes)
        executed = None
        if isinstance(camera, Viewpoint) and noise is not None:
            # shared scenes keep the noise draws they had before designs (by the camera's place in the list)
            stream = [self.protocol.seed, job.rollout, job.camera_index] if scenes == "shared" else [seed, 1]
            camera = noise.perturb(camera, np.random.default_rng(stream))
            executed = camera.as_list()
        torch.manual_seed(seed)  # before the episode starts: a sampling policy's slot takes its stream from here
        env = self.envs[slot]
        nominal = self.cameras[job.camera_index]  # what a camera-aware policy is told: the rig's belief
        env.set_camera(camera, believed=nominal if executed is not None else None)
        obs = env.reset(seed=seed)
        self.actors.start(slot)
        env.timing.clear()
        frames = [obs[env.image_key]] if self.videos and job.rollout < self.videos.rollouts else None
        return _Live(job, obs, executed, frames)

    def _finish(self, slot: int, live: _Live, success: bool) -> RolloutResult:
        env, job = self.envs[slot], live.job
        if live.frames is not None:
            name = f"{camera_label(self.cameras[job.camera_index]).replace(',', '_')}_rollout{job.rollout}.mp4"
            assert self.videos is not None
            write_video(live.frames, Path(self.videos.folder) / name)
        render = env.timing.get("render", 0.0)
        seconds = {"policy": live.policy_seconds, "render": render, "physics": live.step_seconds - render}
        return RolloutResult(job.camera_index, job.rollout, success, live.steps, live.executed, seconds)

    def run(self, jobs: Sequence[Rollout]) -> list[RolloutResult]:
        """Every job's rollout, the environments in lockstep, in the order they end."""
        queue = collections.deque(jobs)
        live = {slot: self._start(slot, queue.popleft()) for slot in range(min(len(self.envs), len(queue)))}
        results = []
        while live:
            slots = sorted(live)
            start = time.perf_counter()
            actions = self.actors.act([live[slot].obs for slot in slots], slots)
            share = (time.perf_counter() - start) / len(slots)
            for slot, action in zip(slots, actions, strict=True):
                rollout, env = live[slot], self.envs[slot]
                start = time.perf_counter()
                rollout.obs, _, _, _ = env.step(action)
                rollout.step_seconds += time.perf_counter() - start
                rollout.policy_seconds += share
                rollout.steps += 1
                if rollout.frames is not None:
                    rollout.frames.append(rollout.obs[env.image_key])
                success = env.is_success()
                if success or rollout.steps >= self.protocol.steps:
                    results.append(self._finish(slot, rollout, success))
                    del live[slot]
                    if queue:
                        live[slot] = self._start(slot, queue.popleft())
        return results

    def close(self) -> None:
        """Close the environments and collect what they leave: robosuite's environments hold reference
        cycles around their simulations, which Python's collector, counting Python objects rather than
        memory, may leave for a long time, so a process evaluating again and again (a search, a
        measurement) would keep about 1 GB per 8 environments of every evaluation it ran."""
        import gc

        for env in self.envs:
            env.close()
        self.envs.clear()
        self.actors = None
        gc.collect()


def camera_label(camera: Camera) -> str:
    return f"{camera.h:g},{camera.v:g}" if isinstance(camera, Viewpoint) else camera.label()


def write_video(frames: Sequence[np.ndarray], path: str | os.PathLike[str], fps: int = 20) -> Path:
    """An mp4 (or a gif, by suffix) of a rollout's frames; written to a temporary name, then renamed."""
    import imageio.v2 as imageio

    from vantage.fileio import atomic_path

    path = Path(path)
    options = {} if path.suffix == ".gif" else {"macro_block_size": 1}
    with atomic_path(path, suffix=path.suffix) as tmp:
        imageio.mimwrite(tmp, list(frames), fps=fps, **options)
    return path
