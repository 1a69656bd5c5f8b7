"""Camera-blind against camera-aware policies on the same data, trained from scratch, on a run's scenes.

For each data arm (D0 plus a collection plan's demonstrations) and each camera input (``none``, or the
family's way: ``plucker`` for every family, ``pose`` for the robomimic families too), one policy is
trained from scratch with the run's family, preset and seed, and evaluated by the run's own jobs in the
run's folder: its final cameras, rollouts and held-out scenes, so every pair of arms is paired scene for
scene. The calibration sweep evaluates each policy over the final views again with the camera placed off
its nominal pose by Gaussian noise of each ``--noise-deg`` (the policy is told the nominal pose);
``--randomized-scenery`` once more in randomized scenery (the arena's textures and lights drawn per rollout).
Each later arm's camera-blind cell is also paired with the first arm's (``vs_first_arm``: the data's effect on
a blind policy, scene for scene). ``--told-default`` evaluates each camera-aware policy once more with its camera
input held at the default camera's pose at every view (the images still drawn from the true one): whether, and
how much, it acts on the map; a camera-blind policy would score the same as it does told the truth. Every cell
records the policy's reliance on its image and camera (:mod:`vantage.training.reliance`): an image reliance of 0 is a
dead image encoder, a policy acting on the robot's state alone.

    .venv/bin/python experiments/camera_input/camera_input.py --config experiments/camera_input/lift_act.yaml \\
        --out runs/camera_input --arm views:77.14,-30;-25.71,0;-77.14,-30;25.71,0 --arm uniform:200x1 \\
        --arm peer:200x1 --camera none --camera plucker [--noise-deg 1 --noise-deg 2 --noise-deg 5] \
        [--randomized-scenery] [--told-default]

An arm is ``views:H,V;H,V;…`` (each view's first ``demos.per_view`` demos, as a run's Dθ) or
``KIND:DEMOSxVIEWS`` (a camera plan, as ``vantage render --cameras`` draws it with the run's seed); a plan
arm ending in ``@randomized`` renders its demonstrations in randomized scenery (D0 stays as recorded).
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "camera_plans"))
from camera_plans import final_records, parse_arm
from vantage.cameras import CAMERA_KEY, pose_vector
from vantage.data.render import render_with_cameras
from vantage.evaluation import CheckpointPolicy, EvaluationProtocol, RewrittenObservations, evaluate
from vantage.evaluation.scenes import PlacementNoise
from vantage.fileio import read_sealed_json, write_json, write_sealed_json
from vantage.pipeline import results as res
from vantage.pipeline.artifacts import RunDir, content_key
from vantage.pipeline.config import RunConfig, load_config
from vantage.pipeline.jobs import DemosJob, demos_key, render_view
from vantage.pipeline.plan_columns import plan_data
from vantage.sim.scenery import FIXED_SCENERY, Scenery
from vantage.sim.tasks import TASKS
from vantage.training import load_policy, read_checkpoint, train
from vantage.training.reliance import reliance_of
from vantage.viewpoints import DEFAULT_VIEW, parse_views


def arm_data(cfg: RunConfig, run: RunDir, arm: str) -> tuple[str, list[Path]]:
    """The arm's name and its datasets besides D0 (rendered, or found by key)."""
    key = demos_key(cfg)
    if arm.startswith("views:"):
        views = parse_views(arm.removeprefix("views:"))
        files = [render_view(run, key, run.demos(key), v, cfg.image_size, cfg.render_profile, first=cfg.demos.per_view)
                 for v in views]  # fmt: skip
        return f"views{len(views)}", files
    arm, randomized = arm.removesuffix("@randomized"), arm.endswith("@randomized")
    name, plan = parse_arm(arm, cfg.seed)
    scenery = Scenery("randomized", cfg.seed) if randomized else FIXED_SCENERY
    out = plan_data(run, cfg, plan, scenery)  # a run's camera-plan column renders the fixed one there too
    render_with_cameras(run.demos(key), plan, out, size=cfg.image_size, profile=cfg.render_profile, progress=True,
                        scenery=scenery)  # fmt: skip
    return name + ("_randomized" if randomized else ""), [out]


def trained_policy(cfg: RunConfig, run: RunDir, d0: str, files: list[Path], camera: str) -> str:
    """A policy of the run's family and preset trained from scratch on D0 ∪ ``files`` with ``camera`` input."""
    p = cfg.policy
    overrides = {**p.training_overrides(), "camera": camera}
    key = content_key("trained", p.family, p.preset, overrides, [Path(d0).name, *(f.name for f in files)], cfg.seed)
    out = run.policy("trained", key)
    started = time.perf_counter()
    ckpt = train(p.family, p.preset, [d0, *files], out, seed=cfg.seed, device=p.device, overrides=overrides)
    if not ckpt.reused:
        run.log_work("train", key, time.perf_counter() - started, camera=camera)
    return str(out)


def held_camera(pose: np.ndarray):
    """An observation rewrite: the camera input at ``pose`` (7,) whatever camera drew the frame."""

    def rewrite(obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        return {**obs, CAMERA_KEY: np.broadcast_to(pose, obs[CAMERA_KEY].shape).astype(obs[CAMERA_KEY].dtype)}

    return rewrite


@dataclass(frozen=True)
class ToldDefaultCamera(CheckpointPolicy):
    """A checkpoint told the task's default camera pose at every step (its images from the true camera)."""

    task: str = "Lift"

    def build(self, env: Any) -> Any:
        pose = TASKS[self.task].rig.pose_for(DEFAULT_VIEW)
        return RewrittenObservations(super().build(env), held_camera(pose_vector(pose.pos, pose.quat_wxyz)))

    def describe(self) -> str:
        return super().describe() + " told the default camera"


def input_reliance(policy: str, d0: str, files: list[Path]) -> dict[str, float]:
    """How much the policy's actions move when its image is another frame's (on D0's frames: 0 for a dead
    image encoder), and its camera (on a plan arm's file, whose demos have cameras of their own)."""
    loaded, _ = load_policy(policy)
    out = {r.key: r.ratio for r in reliance_of(loaded, d0)}
    if len(files) == 1 and CAMERA_KEY in loaded.spec.obs_keys:
        out.update({r.key: r.ratio for r in reliance_of(loaded, files[0]) if r.key == CAMERA_KEY})
    return out


def stressed(cfg: RunConfig, run: RunDir, policy: str, noise_deg: float = 0.0, scenery: Scenery = FIXED_SCENERY,
             told_default: bool = False) -> dict[str, int]:  # fmt: skip
    """Success over the final views on the final scenes with the camera off its nominal pose by ``noise_deg``,
    in ``scenery``'s looks, and (``told_default``) the policy told the default camera, kept by key."""
    rollouts, seed = cfg.evaluation.final_rollout_count(), cfg.evaluation.final_scene_seed()
    condition = {"noise_deg": noise_deg, "scenery": scenery.as_dict()}
    if told_default:  # only then in the key: the other conditions keep the keys they were recorded under
        condition["told"] = "default"
    path = run.evaluation(content_key("stressed", read_checkpoint(policy).key, condition, rollouts, seed))
    record = read_sealed_json(path)
    if record is None:
        noise = PlacementNoise(noise_deg) if noise_deg else None
        protocol = EvaluationProtocol(cfg.task, rollouts=rollouts, seed=seed, scenes=cfg.evaluation.scenes,
                                      horizon=cfg.evaluation.horizon, image_size=cfg.image_size, noise=noise,
                                      scenery=scenery)  # fmt: skip
        source = (ToldDefaultCamera(policy, cfg.policy.device, task=cfg.task) if told_default
                  else CheckpointPolicy(policy, cfg.policy.device))  # fmt: skip
        ev = evaluate(source, cfg.evaluation.final_view_list(), protocol, envs=cfg.evaluation.envs, progress=False)
        counts = {"successes": sum(c.successes for c in ev.cameras), "trials": sum(c.trials for c in ev.cameras)}
        write_sealed_json(path, {**condition, **counts})
        record = read_sealed_json(path)
    return {"successes": record["successes"], "trials": record["trials"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", required=True, help="a run config: task, demos, policy, evaluation, seed")
    parser.add_argument("--out", required=True, help="the run folder the arms are made and evaluated in")
    parser.add_argument("--arm", action="append", required=True, help="views:H,V;… or KIND:DEMOSxVIEWS")
    parser.add_argument("--camera", action="append", required=True, help="none, plucker or pose (repeat)")
    parser.add_argument("--noise-deg", type=float, action="append", default=[], help="calibration error sweep")
    parser.add_argument("--randomized-scenery", action="store_true", help="also evaluate in randomized scenery")
    parser.add_argument("--told-default", action="store_true", help="also evaluate camera-aware policies told the "
                        "default camera at every view")  # fmt: skip
    parser.add_argument("--results", help="results file (default: experiments/camera_input/results_seed<S>.json)")
    args = parser.parse_args()
    cfg = load_config(args.config)
    run = RunDir(args.out)
    d0 = DemosJob(cfg, str(run.root)).run()
    scenes = cfg.evaluation.scenes
    record: dict = {"config": args.config, "seed": cfg.seed, "family": cfg.policy.family,
                    "overrides": cfg.policy.training_overrides(), "arms": {}}  # fmt: skip
    out = Path(args.results or Path(__file__).parent / f"results_seed{cfg.seed}.json")
    first_blind = None  # the first arm's camera-blind records: each later arm's blind cell is paired with them
    for arm in args.arm:
        name, files = arm_data(cfg, run, arm)
        cells: dict = {}
        blind = None
        for camera in args.camera:
            policy = trained_policy(cfg, run, d0, files, camera)
            mine = final_records(cfg, run, policy)
            noise = {f"{deg:g}": stressed(cfg, run, policy, noise_deg=deg) for deg in args.noise_deg}
            cell = {"final": res.final_summary(*mine, scenes=scenes, base=blind).as_json(), "noise": noise}
            if args.randomized_scenery:
                cell["randomized_scenery"] = stressed(cfg, run, policy, scenery=Scenery("randomized", cfg.seed))
            cell["reliance"] = input_reliance(policy, d0, files)
            if args.told_default and camera != "none":
                cell["told_default"] = stressed(cfg, run, policy, told_default=True)
            if camera == "none":
                blind = mine  # the camera-aware cells are paired with it (``final.vs_base``)
                if first_blind is None:
                    first_blind = mine
                else:  # the data's effect on a blind policy: this arm minus the first, scene for scene
                    cell["vs_first_arm"] = res.paired_differences(mine, first_blind, scenes).as_json()
            cells[camera] = cell
            views = cell["final"]["views"]
            print(f"{name} camera={camera}: over Θ {views['successes']}/{views['trials']}")
        record["arms"][name] = cells
        write_json(out, record)  # after every arm: a stopped run leaves the arms it finished (the rest resume by key)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
