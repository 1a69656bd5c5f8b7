"""How far does a policy get without looking? Success over Θ with its image frozen to one frame.

Each checkpoint is evaluated twice on a run config's final views, rollouts and held-out scenes: as it is, and
shown one fixed frame at every step of every rollout (the first frame of D0's first demonstration, drawn at the
default view) in place of its camera's image, while it still reads the robot's state. The two evaluations meet
the same scenes, so their difference is paired rollout for rollout (:func:`vantage.intervals.paired_difference`).
A policy whose success over Θ barely moves when its image is frozen gets that success from the robot's state:
no camera input or camera plan can add to what it does not look at. Each evaluation is kept by key in ``--out``.

    .venv/bin/python experiments/frozen_image/frozen_image.py --config experiments/plans_lift_act/seed0.yaml \\
        --checkpoint checkpoints/lift_act_cpu_faces50 --checkpoint checkpoints/lift_bc_cpu_faces50 \\
        --data runs/frozen_image/view_0_0.hdf5 --out runs/frozen_image --json experiments/frozen_image/results.json
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from vantage.data.hdf5 import demo_names
from vantage.evaluation import CheckpointPolicy, EvaluationProtocol, RewrittenObservations, evaluate
from vantage.fileio import read_sealed_json, write_json, write_sealed_json
from vantage.intervals import over_views, paired_difference, rollout_outcomes
from vantage.pipeline.artifacts import content_key
from vantage.pipeline.config import RunConfig, load_config
from vantage.training import read_checkpoint


def frozen_image(key: str, frame: np.ndarray):
    """An observation rewrite: the image ``key`` replaced by ``frame`` at every step (the state as it is)."""

    def rewrite(obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        if obs[key].shape[1:] != frame.shape:
            raise SystemExit(f"frozen frame {frame.shape} against the camera's {obs[key].shape[1:]}")
        return {**obs, key: np.broadcast_to(frame, obs[key].shape).astype(obs[key].dtype)}

    return rewrite


@dataclass(frozen=True)
class FrozenImagePolicy(CheckpointPolicy):
    """A checkpoint shown the first frame of ``data``'s first demo at every step."""

    data: str = ""

    def build(self, env: Any) -> Any:
        policy = super().build(env)
        with h5py.File(self.data, "r") as f:
            frame = np.asarray(f["data"][demo_names(f)[0]]["obs"][policy.spec.image_key][0])
        return RewrittenObservations(policy, frozen_image(policy.spec.image_key, frame))

    def describe(self) -> str:
        return super().describe() + f" shown one frame of {Path(self.data).name}"


def counted(outcomes: dict[int, dict[int, float]], scenes: str) -> dict:
    """Successes and trials over Θ with the interval of the scene design."""
    successes = int(sum(sum(rollouts.values()) for rollouts in outcomes.values()))
    trials = sum(len(rollouts) for rollouts in outcomes.values())
    return {"successes": successes, "trials": trials, "interval": over_views(outcomes, scenes).as_dict()}


def evaluation(cfg: RunConfig, checkpoint: str, data: str | None, out: Path) -> dict:
    """The checkpoint over the config's final views on its final scenes, as it is (``data`` None) or frozen."""
    rollouts, seed = cfg.evaluation.final_rollout_count(), cfg.evaluation.final_scene_seed()
    views = cfg.evaluation.final_view_list()
    condition = {"frozen": Path(data).name if data else None}
    path = out / f"{content_key('frozen_image', read_checkpoint(checkpoint).key, condition, rollouts, seed)}.json"
    if (record := read_sealed_json(path)) is None:
        protocol = EvaluationProtocol(cfg.task, rollouts=rollouts, seed=seed, scenes=cfg.evaluation.scenes,
                                      horizon=cfg.evaluation.horizon, image_size=cfg.image_size)  # fmt: skip
        source = FrozenImagePolicy(checkpoint, cfg.policy.device, data=data) if data else CheckpointPolicy(checkpoint)
        ev = evaluate(source, views, protocol, envs=cfg.evaluation.envs, label=Path(checkpoint).name)
        record = {**condition, "checkpoint": checkpoint, "rollouts": ev.rollouts}
        write_sealed_json(path, record)
    return record


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", required=True, help="a run config: task, final views, rollouts and scenes")
    parser.add_argument("--checkpoint", action="append", required=True, help="a checkpoint folder (repeat)")
    parser.add_argument("--data", required=True, help="the dataset whose first frame is shown (D0 at the default view)")
    parser.add_argument("--out", required=True, help="folder the evaluations are kept in, by key")
    parser.add_argument("--json", required=True, help="results file")
    args = parser.parse_args()
    cfg = load_config(args.config)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    scenes = cfg.evaluation.scenes
    rows = []
    for checkpoint in args.checkpoint:
        seen, frozen = (rollout_outcomes(evaluation(cfg, checkpoint, d, out)["rollouts"]) for d in (None, args.data))
        row = {"checkpoint": checkpoint, "as_is": counted(seen, scenes), "frozen": counted(frozen, scenes),
               "frozen_minus_as_is": paired_difference(frozen, seen, scenes).as_dict()}  # fmt: skip
        rows.append(row)
        (a, f), d = (row[k] for k in ("as_is", "frozen")), row["frozen_minus_as_is"]
        print(
            f"{checkpoint}: over Θ {a['successes']}/{a['trials']} as it is, {f['successes']}/{f['trials']} with "
            f"its image frozen ({100 * d['mean']:+.1f} [{100 * d['low']:+.1f}, {100 * d['high']:+.1f}] points)"
        )
    write_json(Path(args.json), {"config": args.config, "data": Path(args.data).name, "checkpoints": rows})


if __name__ == "__main__":
    main()
