"""Success rates by rollouts: over a set of views, under a moving camera, under placement noise.

Protocol (fair between policies, reproducible):

* the first observation of every rollout is rendered from the target camera;
* policy and environment are built once per worker process, not once per rollout;
* the initial scene of rollout *i* from camera *c* depends on (seed, *c*, *i*) and nothing else
  (:func:`scene_seed`): the same for every policy — common random numbers, so two policies meet the
  same initial states — but a scene of its own at every camera, so K views × n rollouts are K·n
  independent draws and not n scenes seen K times (``scenes="shared"`` keeps one scene per rollout
  index at every camera, the protocol before version 2, for a study of the views of one scene);
  a camera is named by its view (or its path), never by its place in a list, so a camera's outcomes
  do not depend on which other cameras were evaluated with it; placement noise follows the scene;
* torch is seeded with the scene seed before each rollout, so stochastic policies repeat;
* a rollout stops at success or at the task horizon.

Each worker steps ``envs`` environments in lockstep and runs the policy once per step on the batch
of their observations (:meth:`vantage.policies.base.Policy.act_batch`, one slot per environment); a
rollout that ends hands its slot to the next rollout of the worker's chunk. Rollouts are cut into
chunks of ``ROLLOUTS_PER_SLOT × envs`` in a fixed order and a chunk always runs the same way, so which
rollouts share a batch depends on ``envs`` only: results are identical for any number of workers at
a given ``envs`` (and agree with ``envs = 1`` up to the floating-point rounding of batched inference).

The mean over a view set weighs views equally; its standard error and interval are those of the scene
design (:mod:`vantage.intervals`).
"""

from __future__ import annotations

import collections
import hashlib
import math
import os
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, Protocol

import numpy as np

from vantage.errors import SettingError, VantageError
from vantage.execution import map_ordered
from vantage.intervals import Interval, SceneDesign, check_design, over_views
from vantage.sim.meshes import ROBOSUITE_PROFILE
from vantage.sim.tasks import get_task
from vantage.viewpoints import H_RANGE, V_RANGE, CameraPath, Viewpoint

if TYPE_CHECKING:
    from vantage.sim.env import Actor, ControlPath
    from vantage.spool import Spool

EVAL_SEED_BASE = 1_000_000_000
NoiseKind = Literal["gaussian", "uniform"]


class PolicySource(Protocol):
    """Picklable recipe for a policy, built once inside each worker."""

    def build(self, env: Any) -> Actor: ...

    def describe(self) -> str: ...


@dataclass(frozen=True)
class CheckpointPolicy:
    """A trained checkpoint folder (``vantage train`` / ``vantage finetune``); ``acting``: (key, value)
    pairs of the family's settings of how it acts (e.g. ACT's ``temporal_ensemble``), weights unchanged."""

    path: str
    device: str = "cpu"
    acting: tuple[tuple[str, Any], ...] = ()

    @property
    def render_profile(self) -> str:
        """The render profile of the images the policy was trained on: evaluation draws the same way."""
        from vantage.training import read_checkpoint

        return str(read_checkpoint(self.path).meta["spec"].get("render_profile", ROBOSUITE_PROFILE))

    def build(self, env: Any) -> Actor:
        from vantage.training import load_policy

        policy, _ = load_policy(self.path, self.device, dict(self.acting))
        if policy.spec.image_size != env.image_size:
            raise VantageError(
                f"{self.path}: trained on {policy.spec.image_size}px images, evaluated at {env.image_size}px: "
                f"use --size {policy.spec.image_size}"
            )
        if policy.spec.render_profile != env.profile:
            raise VantageError(
                f"{self.path}: trained on images of render profile {policy.spec.render_profile!r}, "
                f"evaluated with {env.profile!r}: evaluate with the policy's own profile"
            )
        return policy

    def describe(self) -> str:
        return self.path + "".join(f" {key}={value}" for key, value in self.acting)


@dataclass(frozen=True)
class ExpertPolicy:
    """The task's scripted expert (privileged state): a reference whose success is known."""

    task: str

    def build(self, env: Any) -> Actor:
        from vantage.sim.experts import make_expert

        return make_expert(self.task, env)

    def describe(self) -> str:
        return f"expert:{self.task}"


@dataclass(frozen=True)
class PlacementNoise:
    """Noise on the executed camera placement, in degrees on (h, v), clipped to Θ."""

    scale_deg: float
    kind: NoiseKind = "gaussian"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.scale_deg) and self.scale_deg >= 0):
            raise SettingError("noise_deg", self.scale_deg, "give a non-negative number of degrees")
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
    def scenes(self) -> SceneDesign:
        return self.settings.get("scenes", "shared")  # an evaluation recorded before designs had shared scenes

    def interval(self) -> Interval:
        """The mean with the standard error and 95% interval of its scene design (:mod:`vantage.intervals`)."""
        outcomes: dict[int, dict[int, float]] = {}
        for record in self.rollouts:
            outcomes.setdefault(record["camera"], {})[int(record["rollout"])] = float(bool(record["success"]))
        return over_views(outcomes, self.scenes)

    @property
    def stderr(self) -> float:
        return self.interval().stderr

    def as_dict(self) -> dict[str, Any]:
        interval = self.interval()
        return {
            "mean": self.mean,
            "stderr": interval.stderr,
            "interval": interval.as_dict(),
            "cameras": [c.as_dict() for c in self.cameras],
            "settings": self.settings,
            "step_seconds": self.step_seconds,
            "rollouts": self.rollouts,
        }


def camera_identity(camera: Camera) -> str:
    """What names a camera in its scenes' seeds: the view, or the path's start, step and name."""
    if isinstance(camera, Viewpoint):
        return f"view {camera.h:.6f},{camera.v:.6f}"
    return f"path {camera.dv:.6f},{camera.dh:.6f} from {camera.start.h:.6f},{camera.start.v:.6f} {camera.name}"


def scene_seed(seed: int, rollout: int, camera: Camera | None = None, scenes: SceneDesign = "per_view") -> int:
    """The initial scene of rollout ``rollout`` from ``camera``, the same for every policy.

    Per-view scenes: ``EVAL_SEED_BASE`` + a 30-bit digest of (seed, camera, rollout), so every camera of
    an evaluation gets scenes of its own. Shared scenes: ``EVAL_SEED_BASE + seed·100000 + rollout`` at
    every camera (the protocol before version 2). Both lie at or above ``EVAL_SEED_BASE``, never a
    demonstration's seed.
    """
    if check_design(scenes) == "shared":
        return EVAL_SEED_BASE + seed * 100_000 + rollout
    if camera is None:
        raise VantageError("per-view scenes need the camera: give scene_seed its camera")
    digest = hashlib.sha256(f"{seed}|{camera_identity(camera)}|{rollout}".encode()).digest()
    return EVAL_SEED_BASE + int.from_bytes(digest[:8], "big") % (1 << 30)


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


class _Evaluator:
    """``envs`` environments and one policy, reused for every rollout a process runs."""

    def __init__(self, source: PolicySource, task: str, cameras: Sequence[Camera], settings: dict[str, Any]) -> None:
        from vantage.sim.env import ViewpointEnv

        self.cameras = list(cameras)
        self.settings = settings
        self.envs = [
            ViewpointEnv(
                task,
                seed=settings["seed"],
                image_size=settings["image_size"],
                profile=settings["profile"],
                control=settings["control"],
                culling=settings["control"] == "lean",  # robosuite's: the old path, every geom drawn
            )
            for _ in range(settings["envs"])
        ]
        for env in self.envs[1:]:  # one task and seed: one renderer draws them all
            env.share_renderer(self.envs[0])
        self.actors = _SlotActors(source, self.envs)
        if settings["control"] == "lean" and self.actors.policy is not None:
            for env in self.envs:  # robosuite would compute the others at every step for nothing
                env.keep_observations(self.actors.policy.spec.obs_keys)
        noise = settings.get("noise")
        self.noise = PlacementNoise(**noise) if noise else None

    def _start(self, slot: int, job: Rollout) -> _Live:
        import torch

        camera = self.cameras[job.camera_index]
        scenes = self.settings["scenes"]
        seed = scene_seed(self.settings["seed"], job.rollout, camera, scenes)
        executed = None
        if isinstance(camera, Viewpoint) and self.noise is not None:
            # shared scenes keep the noise draws they had before designs (by the camera's place in the list)
            stream = [self.settings["seed"], job.rollout, job.camera_index] if scenes == "shared" else [seed, 1]
            camera = self.noise.perturb(camera, np.random.default_rng(stream))
            executed = camera.as_list()
        torch.manual_seed(seed)  # before the episode starts: a sampling policy's slot takes its stream from here
        env = self.envs[slot]
        env.set_camera(camera)
        obs = env.reset(seed=seed)
        self.actors.start(slot)
        env.timing.clear()
        video_dir = self.settings.get("video_dir")
        frames = [obs[env.image_key]] if video_dir and job.rollout < self.settings["video_rollouts"] else None
        return _Live(job, obs, executed, frames)

    def _finish(self, slot: int, live: _Live, success: bool) -> RolloutResult:
        env, job = self.envs[slot], live.job
        if live.frames is not None:
            name = f"{_label(self.cameras[job.camera_index]).replace(',', '_')}_rollout{job.rollout}.mp4"
            write_video(live.frames, Path(self.settings["video_dir"]) / name)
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
                if success or rollout.steps >= self.settings["horizon"]:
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
    envs: int = 1,
    horizon: int | None = None,
    image_size: int = 84,
    noise: PlacementNoise | None = None,
    video_dir: str | os.PathLike[str] | None = None,
    video_rollouts: int = 1,
    progress: bool = True,
    label: str = "evaluate",
    control: ControlPath = "lean",
    spool: Spool | None = None,
    scenes: SceneDesign = "per_view",
) -> Evaluation:
    """Success of ``source`` from each camera (static views or moving paths), ``rollouts`` each; ``envs``
    environments per worker in lockstep, the policy acting on their batch. ``control="lean"`` steps the
    environments through the lean control path (:class:`~vantage.sim.env.ViewpointEnv`), computes
    only the observations the policy reads and skips drawing meshes outside the view; ``"robosuite"``
    keeps robosuite's own step, its controllers, every observable and every geom drawn (the old path,
    the baseline of speed checks). Both give identical physics, observations and images.
    With a ``spool`` (:mod:`vantage.spool`; its key must cover these arguments) each lockstep group of
    rollouts is kept as it ends, and an evaluation stopped by a kill, started again, runs only the rest:
    a rollout's result depends on its scene and camera alone. ``scenes``: a scene of its own per
    (camera, rollout) (``per_view``), or one per rollout index at every camera (``shared``)."""
    task = get_task(task_name)
    if rollouts < 1:
        raise SettingError("rollouts", rollouts, "give at least 1")
    if workers < 1:
        raise SettingError("workers", workers, "give at least 1")
    if envs < 1:
        raise SettingError("envs", envs, "give at least 1 environment per worker")
    if not cameras:
        raise VantageError("no views to evaluate: give a view set, e.g. grid67")
    try:
        check_design(scenes)
    except ValueError as exc:
        raise VantageError(str(exc)) from None
    settings = {
        "task": task.name,
        "policy": source.describe(),
        "rollouts": rollouts,
        "seed": seed,
        "horizon": horizon or task.horizon,
        "image_size": image_size,
        "noise": asdict(noise) if noise else None,
        "envs": envs,
        # the policy's training images' profile (its checkpoint says); the scripted expert sees full ones
        "profile": getattr(source, "render_profile", ROBOSUITE_PROFILE),
        "video_dir": str(video_dir) if video_dir else None,
        "video_rollouts": video_rollouts,
        "control": control,
        "scenes": scenes,
    }
    jobs = [Rollout(c, i) for i in range(rollouts) for c in range(len(cameras))]
    if spool is not None:  # its entries are lists of rollout results, kept and read back as plain data
        spool = spool.holding(RolloutResult)
    done = map_ordered(
        _Evaluator.run,
        rollout_chunks(jobs, envs),
        partial(_Evaluator, source, task.name, list(cameras), settings),
        workers=workers,
        desc=label,
        unit="rollout",
        progress=progress,
        weight=len,
        postfix=lambda chunks: {"success": f"{np.mean([r.success for c in chunks for r in c]):.2f}"},
        spool=spool,
    )
    results = [result for chunk in done for result in chunk]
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
    actor: Actor,
    dataset: str | os.PathLike[str],
    task_name: str,
    view: Viewpoint,
    *,
    horizon_factor: float = 2.0,
    limit: int | None = None,
) -> list[bool]:
    """Does ``actor`` succeed from each demonstration's own initial state (``states[0]``)?

    The check of a policy trained on those very demos (it should reproduce them; one that fails its
    own scenes has not fitted its data, one that only fails new scenes does not generalise): each
    episode runs for ``horizon_factor`` × the longest demo's length, torch seeded with 0, from
    ``view``; ``limit`` keeps the first that many demonstrations. A demo with its scene seed
    (``vantage_seed``) starts exactly as it was recorded (:meth:`ViewpointEnv.reset_to`).
    """
    import torch

    from vantage.data.hdf5 import demo_names, open_dataset, render_profile_of
    from vantage.sim.env import ViewpointEnv

    with open_dataset(dataset) as f:
        names = demo_names(f)[:limit]
        starts = [np.asarray(f[f"data/{n}/states"][0]) for n in names]
        seeds = [f[f"data/{n}"].attrs.get("vantage_seed") for n in names]  # a Vantage demo's scene seed
        horizon = math.ceil(horizon_factor * max(len(f[f"data/{n}/actions"]) for n in names))
        size = next(int(v.shape[1]) for k, v in f[f"data/{names[0]}/obs"].items() if k.endswith("_image"))
        profile = render_profile_of(f)
    results = []
    with ViewpointEnv(task_name, seed=0, image_size=size, profile=profile) as env:
        env.set_camera(view)
        for state, seed in zip(starts, seeds, strict=True):
            obs = env.reset_to(state, seed=None if seed is None else int(seed))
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
