"""A fixed-arena policy in randomized scenery: the shipped ACT π0 at the default view, rollout by rollout
on the same scenes in robosuite's fixed arena and in randomized looks, and the paired difference.

    .venv/bin/python experiments/scenery_shift/scenery_shift.py \\
        [--policy checkpoints/lift_act_cpu_faces50 --task Lift] [--rollouts 30] [--seed 1] [--envs 6] \\
        [--out benchmarks/results/scenery_shift]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from vantage.evaluation import CheckpointPolicy, EvaluationProtocol, evaluate
from vantage.fileio import write_json
from vantage.intervals import paired_difference
from vantage.sim.scenery import Scenery
from vantage.viewpoints import DEFAULT_VIEW


def outcomes(evaluation: dict) -> dict[str, dict[int, float]]:
    """An evaluation of the default view as rollout → outcome (one camera)."""
    return {"default": {int(r["rollout"]): float(r["success"]) for r in evaluation["views"]["rollouts"]}}


def summary(fixed: dict, randomized: dict) -> dict:
    """Each scenery's successes and the paired difference (randomized − fixed) with its t interval."""
    diff = paired_difference(outcomes(randomized), outcomes(fixed), "per_view")
    counts = {
        name: {"successes": int(sum(outcomes(e)["default"].values())), "trials": len(outcomes(e)["default"])}
        for name, e in (("fixed", fixed), ("randomized", randomized))
    }
    paired = {"mean": diff.mean, "low": diff.low, "high": diff.high, "clusters": diff.clusters, "p_value": diff.p_value}
    return {**counts, "randomized_minus_fixed": paired}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", default="checkpoints/lift_act_cpu_faces50")
    parser.add_argument("--task", default="Lift", help="the task the policy was trained on")
    parser.add_argument("--rollouts", type=int, default=30)
    parser.add_argument("--seed", type=int, default=1, help="the evaluation seed: the same scenes for both")
    parser.add_argument("--envs", type=int, default=6)
    parser.add_argument("--out", default="benchmarks/results/scenery_shift")
    args = parser.parse_args()
    out = Path(args.out)
    task = args.task
    evaluations = {}
    for kind in ("fixed", "randomized"):
        path = out / f"act_default_{kind}.json"
        if not path.exists():  # each evaluation is kept as it finishes: a rerun goes on with the other
            protocol = EvaluationProtocol(task, args.rollouts, seed=args.seed, scenery=Scenery(kind))
            ev = evaluate(CheckpointPolicy(args.policy), [DEFAULT_VIEW], protocol, envs=args.envs, label=kind)
            write_json(path, {"views": ev.as_dict()})
        evaluations[kind] = json.loads(path.read_text())
    result = summary(evaluations["fixed"], evaluations["randomized"])
    write_json(out / "summary.json", result)
    d = result["randomized_minus_fixed"]
    print(f"fixed {result['fixed']['successes']}/{result['fixed']['trials']}, randomized "
          f"{result['randomized']['successes']}/{result['randomized']['trials']}: {100 * d['mean']:+.1f} points "
          f"[{100 * d['low']:+.1f}, {100 * d['high']:+.1f}] (paired t over {d['clusters']} rollouts)")  # fmt: skip


if __name__ == "__main__":
    main()
