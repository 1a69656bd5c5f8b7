"""Success of a policy from each camera (static views or moving paths), spread over worker processes; and
an expert's (or any actor's) success from a dataset's own demonstration starts."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from functools import partial
from typing import TYPE_CHECKING

import numpy as np

from vantage.errors import SettingError, VantageError
from vantage.evaluation.lockstep import LockstepEvaluator, Rollout, RolloutResult, camera_label, rollout_chunks
from vantage.evaluation.protocol import EvaluationProtocol, Videos
from vantage.evaluation.results import CameraResult, Evaluation
from vantage.evaluation.scenes import Camera
from vantage.evaluation.sources import PolicySource
from vantage.execution import map_ordered
from vantage.sim.meshes import ROBOSUITE_PROFILE
from vantage.viewpoints import Viewpoint

if TYPE_CHECKING:
    from vantage.sim.env import Actor
    from vantage.spool import Spool


def evaluate(
    source: PolicySource,
    cameras: Sequence[Camera],
    protocol: EvaluationProtocol,
    *,
    workers: int = 1,
    envs: int = 1,
    videos: Videos | None = None,
    progress: bool = True,
    label: str = "evaluate",
    spool: Spool | None = None,
) -> Evaluation:
    """Success of ``source`` from each camera (static views or moving paths) under ``protocol``; ``envs``
    environments per worker in lockstep, the policy acting on their batch, ``workers`` processes.
    ``protocol.control="lean"`` steps the environments through the lean control path
    (:class:`~vantage.sim.env.ViewpointEnv`), computes only the observations the policy reads and skips
    drawing meshes outside the view; ``"robosuite"`` keeps robosuite's own step, its controllers, every
    observable and every geom drawn (the old path, the baseline of speed checks). Both give identical
    physics, observations and images. With a ``spool`` (:mod:`vantage.spool`; its key must cover the
    protocol, the policy, the cameras and ``envs``) each lockstep group of rollouts is kept as it ends,
    and an evaluation stopped by a kill, started again, runs only the rest: a rollout's result depends on
    its scene and camera alone."""
    if workers < 1:
        raise SettingError("workers", workers, "give at least 1")
    if envs < 1:
        raise SettingError("envs", envs, "give at least 1 environment per worker")
    if not cameras:
        raise VantageError("no views to evaluate: give a view set, e.g. grid67")
    # the policy's training images' profile (its checkpoint says); the scripted expert sees full ones
    profile = getattr(source, "render_profile", ROBOSUITE_PROFILE)
    settings = {
        **protocol.record(),
        "policy": source.describe(),
        "envs": envs,
        "profile": profile,
        "video_dir": videos.folder if videos else None,
        "video_rollouts": videos.rollouts if videos else 1,
        "workers": workers,
    }
    rollouts = protocol.rollouts
    jobs = [Rollout(c, i) for i in range(rollouts) for c in range(len(cameras))]
    if spool is not None:  # its entries are lists of rollout results, kept and read back as plain data
        spool = spool.holding(RolloutResult)
    done = map_ordered(
        LockstepEvaluator.run,
        rollout_chunks(jobs, envs),
        partial(LockstepEvaluator, source, list(cameras), protocol, envs, profile, videos),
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
                camera=camera_label(camera),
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
    return Evaluation(per_camera, settings, timing, records)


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
