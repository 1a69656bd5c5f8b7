"""Success rates by rollouts: over a set of views, under a moving camera, under placement noise.

Protocol (fair between policies, reproducible):

* the first observation of every rollout is rendered from the target camera;
* policy and environment are built once per worker process, not once per rollout;
* the initial scene of rollout *i* depends only on (seed, *i*): scene seed
  ``EVAL_SEED_BASE + seed·100000 + i`` (never a demonstration's seed), the same for every view
  and every policy — common random numbers, so two policies meet the same initial states;
  placement noise of rollout *i* at view *j* depends only on (seed, *i*, *j*);
* torch is seeded with the scene seed before each rollout, so stochastic policies repeat;
* a rollout stops at success or at the task horizon.

Results are therefore identical for any number of workers. The mean over a view set weighs
views equally; its standard error is the binomial one, √(Σ_j p_j(1−p_j)/n_j) / K.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal, Protocol

import numpy as np
from tqdm import tqdm

from vantage.errors import VantageError
from vantage.sim.tasks import get_task
from vantage.viewpoints import H_RANGE, V_RANGE, CameraPath, Viewpoint

EVAL_SEED_BASE = 1_000_000_000
NoiseKind = Literal["gaussian", "uniform"]


class Actor(Protocol):
    def reset(self) -> None: ...

    def act(self, obs: dict[str, np.ndarray]) -> np.ndarray: ...


class PolicySource(Protocol):
    """Picklable recipe for a policy, built once inside each worker."""

    def build(self, env: Any) -> Actor: ...

    def describe(self) -> str: ...


@dataclass(frozen=True)
class CheckpointPolicy:
    """A trained checkpoint folder (``vantage train`` / ``vantage finetune``)."""

    path: str
    device: str = "cpu"

    def build(self, env: Any) -> Actor:
        from vantage.training import load_policy

        policy, _ = load_policy(self.path, self.device)
        if policy.spec.image_size != env.image_size:
            raise VantageError(
                f"{self.path}: trained on {policy.spec.image_size}px images, evaluated at {env.image_size}px: "
                f"use --size {policy.spec.image_size}"
            )
        return policy

    def describe(self) -> str:
        return self.path


@dataclass(frozen=True)
class ExpertPolicy:
    """The task's scripted expert (privileged state): a reference whose success is known."""

    task: str

    def build(self, env: Any) -> Actor:
        from vantage.sim.experts import make_expert

        return _BoundExpert(make_expert(self.task), env)

    def describe(self) -> str:
        return f"expert:{self.task}"


class _BoundExpert:
    def __init__(self, expert: Any, env: Any) -> None:
        self.expert, self.env = expert, env

    def reset(self) -> None:
        self.expert.reset(self.env)

    def act(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        return self.expert.act(self.env, obs)


@dataclass(frozen=True)
class PlacementNoise:
    """Noise on the executed camera placement, in degrees on (h, v), clipped to Θ."""

    scale_deg: float
    kind: NoiseKind = "gaussian"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.scale_deg) and self.scale_deg >= 0):
            raise VantageError(f"--noise-deg {self.scale_deg}: give a non-negative number of degrees")
        if self.kind not in ("gaussian", "uniform"):
            raise VantageError(f"unknown noise {self.kind!r}: use gaussian or uniform")

    def perturb(self, view: Viewpoint, rng: np.random.Generator) -> Viewpoint:
        if self.scale_deg == 0:
            return view
        if self.kind == "gaussian":
            dh, dv = rng.normal(0.0, self.scale_deg, 2)
        else:
            dh, dv = rng.uniform(-self.scale_deg, self.scale_deg, 2)
        return Viewpoint(float(np.clip(view.h + dh, *H_RANGE)), float(np.clip(view.v + dv, *V_RANGE)))


Camera = Viewpoint | CameraPath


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


@dataclass
class CameraResult:
    camera: str
    view: list[float] | None
    successes: int
    trials: int

    @property
    def rate(self) -> float:
        return self.successes / self.trials if self.trials else float("nan")

    def as_dict(self) -> dict[str, Any]:
        return {**asdict(self), "rate": self.rate}


@dataclass
class Evaluation:
    """Per-camera results and their mean with its binomial standard error."""

    cameras: list[CameraResult]
    settings: dict[str, Any]
    step_seconds: dict[str, float]
    rollouts: list[dict[str, Any]] = field(default_factory=list)  # per rollout: camera, index, success, steps

    @property
    def mean(self) -> float:
        return float(np.mean([c.rate for c in self.cameras]))

    @property
    def stderr(self) -> float:
        variances = [c.rate * (1 - c.rate) / c.trials for c in self.cameras]
        return float(math.sqrt(sum(variances)) / len(self.cameras))

    def as_dict(self) -> dict[str, Any]:
        return {
            "mean": self.mean,
            "stderr": self.stderr,
            "cameras": [c.as_dict() for c in self.cameras],
            "settings": self.settings,
            "step_seconds": self.step_seconds,
            "rollouts": self.rollouts,
        }


def scene_seed(seed: int, rollout: int) -> int:
    """The initial scene of rollout ``rollout``: the same for every view and policy."""
    return EVAL_SEED_BASE + seed * 100_000 + rollout


class _Evaluator:
    """One environment and one policy, reused for every rollout a process runs."""

    def __init__(self, source: PolicySource, task: str, cameras: Sequence[Camera], settings: dict[str, Any]) -> None:
        import torch

        from vantage.sim.env import ViewpointEnv

        torch.set_num_threads(settings["torch_threads"])
        self.cameras = list(cameras)
        self.settings = settings
        self.env = ViewpointEnv(task, seed=settings["seed"], image_size=settings["image_size"])
        self.actor = source.build(self.env)
        noise = settings.get("noise")
        self.noise = PlacementNoise(**noise) if noise else None

    def run(self, job: Rollout) -> RolloutResult:
        import torch

        camera = self.cameras[job.camera_index]
        executed = None
        if isinstance(camera, Viewpoint) and self.noise is not None:
            rng = np.random.default_rng([self.settings["seed"], job.rollout, job.camera_index])
            camera = self.noise.perturb(camera, rng)
            executed = camera.as_list()
        seed = scene_seed(self.settings["seed"], job.rollout)
        torch.manual_seed(seed)
        self.env.set_camera(camera)
        timing = {"policy": 0.0, "step": 0.0}
        obs = self.env.reset(seed=seed)
        self.actor.reset()
        self.env.timing.clear()
        video_dir = self.settings.get("video_dir")
        frames = [obs[self.env.image_key]] if video_dir and job.rollout < self.settings["video_rollouts"] else None
        success, steps = False, 0
        for steps in range(1, self.settings["horizon"] + 1):  # noqa: B007  (steps is reported)
            start = time.perf_counter()
            action = self.actor.act(obs)
            mid = time.perf_counter()
            obs, _, _, _ = self.env.step(action)
            timing["policy"] += mid - start
            timing["step"] += time.perf_counter() - mid
            if frames is not None:
                frames.append(obs[self.env.image_key])
            if self.env.is_success():
                success = True
                break
        if frames is not None:
            name = f"{_label(self.cameras[job.camera_index]).replace(',', '_')}_rollout{job.rollout}.mp4"
            write_video(frames, Path(video_dir) / name)
        render = self.env.timing.get("render", 0.0)
        seconds = {"policy": timing["policy"], "render": render, "physics": timing["step"] - render}
        return RolloutResult(job.camera_index, job.rollout, success, steps, executed, seconds)

    def close(self) -> None:
        self.env.close()


_worker: dict[str, _Evaluator] = {}


def _init_worker(source: PolicySource, task: str, cameras: list[Camera], settings: dict[str, Any]) -> None:
    # Each worker process renders on one llvmpipe thread: N workers on N cores, not N × N threads.
    os.environ.setdefault("LP_NUM_THREADS", "1")
    _worker["evaluator"] = _Evaluator(source, task, cameras, settings)


def _run(job: Rollout) -> RolloutResult:
    return _worker["evaluator"].run(job)


def _label(camera: Camera) -> str:
    return f"{camera.h:g},{camera.v:g}" if isinstance(camera, Viewpoint) else camera.label()


def evaluate(
    source: PolicySource,
    task_name: str,
    cameras: Sequence[Camera],
    *,
    rollouts: int,
    seed: int = 0,
    workers: int = 1,
    horizon: int | None = None,
    image_size: int = 84,
    noise: PlacementNoise | None = None,
    video_dir: str | os.PathLike[str] | None = None,
    video_rollouts: int = 1,
    progress: bool = True,
    label: str = "evaluate",
) -> Evaluation:
    """Success of ``source`` from each camera (static views or moving paths), ``rollouts`` each."""
    task = get_task(task_name)
    if rollouts < 1:
        raise VantageError(f"--rollouts {rollouts}: give at least 1")
    if workers < 1:
        raise VantageError(f"--workers {workers}: give at least 1")
    if not cameras:
        raise VantageError("no views to evaluate: give a view set, e.g. --views grid67")
    settings = {
        "task": task.name,
        "policy": source.describe(),
        "rollouts": rollouts,
        "seed": seed,
        "horizon": horizon or task.horizon,
        "image_size": image_size,
        "noise": asdict(noise) if noise else None,
        "torch_threads": 1,  # per process; more threads were measured slower on a shared CPU
        "video_dir": str(video_dir) if video_dir else None,
        "video_rollouts": video_rollouts,
    }
    jobs = [Rollout(c, i) for i in range(rollouts) for c in range(len(cameras))]
    results: list[RolloutResult] = []
    bar = tqdm(total=len(jobs), desc=label, unit="rollout", disable=not progress)

    def record(result: RolloutResult) -> None:
        results.append(result)
        bar.update(1)
        bar.set_postfix(success=f"{np.mean([r.success for r in results]):.2f}")

    if workers == 1:
        evaluator = _Evaluator(source, task.name, cameras, settings)
        try:
            for job in jobs:
                record(evaluator.run(job))
        finally:
            evaluator.close()
    else:
        context = multiprocessing.get_context("spawn")
        init = (source, task.name, list(cameras), settings)
        with context.Pool(min(workers, len(jobs)), initializer=_init_worker, initargs=init) as pool:
            for result in pool.imap_unordered(_run, jobs, chunksize=1):
                record(result)
    bar.close()
    per_camera = []
    for index, camera in enumerate(cameras):
        mine = [r for r in results if r.camera_index == index]
        per_camera.append(
            CameraResult(
                camera=_label(camera),
                view=camera.as_list() if isinstance(camera, Viewpoint) else None,
                successes=sum(r.success for r in mine),
                trials=len(mine),
            )
        )
    steps = sum(r.steps for r in results)
    split = {k: sum(r.seconds[k] for r in results) / steps * 1000 for k in ("physics", "render", "policy")}
    records = [
        {"camera": r.camera_index, "rollout": r.rollout, "success": r.success, "steps": r.steps, "executed": r.executed}
        for r in sorted(results, key=lambda r: (r.camera_index, r.rollout))
    ]
    timing = {f"{k}_ms": v for k, v in split.items()}
    return Evaluation(per_camera, {**settings, "workers": workers}, timing, records)


def success_from_demo_starts(
    actor: Actor, dataset: str | os.PathLike[str], task_name: str, view: Viewpoint, *, horizon_factor: float = 2.0
) -> list[bool]:
    """Does ``actor`` succeed from each demonstration's own initial state (``states[0]``)?

    The check of a policy trained on those very demos (it should reproduce them): each episode runs
    for ``horizon_factor`` × the longest demo's length, torch seeded with 0, from ``view``.
    """
    import torch

    from vantage.data.hdf5 import demo_names, open_dataset
    from vantage.sim.env import ViewpointEnv

    with open_dataset(dataset) as f:
        names = demo_names(f)
        starts = [np.asarray(f[f"data/{n}/states"][0]) for n in names]
        horizon = math.ceil(horizon_factor * max(len(f[f"data/{n}/actions"]) for n in names))
        size = next(int(v.shape[1]) for k, v in f[f"data/{names[0]}/obs"].items() if k.endswith("_image"))
    results = []
    with ViewpointEnv(task_name, seed=0, image_size=size) as env:
        env.set_camera(view)
        for state in starts:
            obs = env.reset_to(state)
            torch.manual_seed(0)  # before reset: a sampling policy's episode takes its stream from here
            actor.reset()
            success = False
            for _ in range(horizon):
                obs, *_ = env.step(actor.act(obs))
                if env.is_success():
                    success = True
                    break
            results.append(success)
    return results


def write_video(frames: Sequence[np.ndarray], path: str | os.PathLike[str], fps: int = 20) -> Path:
    """An mp4 (or a gif, by suffix) of a rollout's frames; written to a temporary name, then renamed."""
    import imageio.v2 as imageio

    from vantage.fileio import atomic_path

    path = Path(path)
    options = {} if path.suffix == ".gif" else {"macro_block_size": 1}
    with atomic_path(path, suffix=path.suffix) as tmp:
        imageio.mimwrite(tmp, list(frames), fps=fps, **options)
    return path
