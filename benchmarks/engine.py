"""The lockstep evaluator: rollouts per CPU-second for N environments per worker, side by side.

One worker process, the same policy, views, scenes and horizon for every N; each N runs
``--repeats`` times, the N values alternating so that a busy spell of the shared machine falls on
all of them. Reported per N: rollouts per second of wall time on one core (the best repeat, start-up
included), its ratio to N = 1, the per-step cost split (physics, render, policy; the policy's time
per rollout-step, a batched call shared among the slots it served), and the success count with a
two-proportion z against N = 1 (the same scenes: the counts may differ only where batched
inference's rounding changes an outcome).

    .venv/bin/python benchmarks/engine.py [--policy runs/lift_bc0] [--envs 1,4,8] [--rollouts 4] [--repeats 2]
"""

from __future__ import annotations

import argparse
import time

from _report import ROOT, machine, publish
from evaluation import THROUGHPUT_VIEWS
from finetune import fmt, two_proportion_z
from vantage.evaluation import CheckpointPolicy, evaluate


def one_run(source: CheckpointPolicy, envs: int, rollouts: int, horizon: int | None) -> dict:
    started = time.perf_counter()
    result = evaluate(source, "Lift", THROUGHPUT_VIEWS, rollouts=rollouts, horizon=horizon, envs=envs, progress=False)
    seconds = time.perf_counter() - started
    count = {"successes": sum(c.successes for c in result.cameras), "trials": sum(c.trials for c in result.cameras)}
    steps = sum(r["steps"] for r in result.rollouts)
    return {"rollouts_per_s": count["trials"] / seconds, "steps": steps, "count": count, "split": result.step_seconds}


def measure(source: CheckpointPolicy, envs_list: list[int], rollouts: int, horizon: int | None, repeats: int) -> dict:
    runs: dict[int, list[dict]] = {n: [] for n in envs_list}
    for _ in range(repeats):
        for n in envs_list:
            runs[n].append(one_run(source, n, rollouts, horizon))
    best = {n: max(runs[n], key=lambda r: r["rollouts_per_s"]) for n in envs_list}
    base = best[envs_list[0]]
    rows = {}
    for n in envs_list:
        r = best[n]
        rows[str(n)] = {
            "rollouts_per_s": r["rollouts_per_s"],
            "all_rollouts_per_s": [run["rollouts_per_s"] for run in runs[n]],
            "ratio": r["rollouts_per_s"] / base["rollouts_per_s"],
            "split_ms": r["split"],
            "count": r["count"],
            "z_vs_first": two_proportion_z(r["count"], base["count"]),
            "counts_identical_across_repeats": len({str(run["count"]) for run in runs[n]}) == 1,
        }
    return rows


def markdown(result: dict, command: str) -> str:
    rows = []
    for n, r in result["envs"].items():
        split = r["split_ms"]
        rows.append(
            f"| {n} | {r['rollouts_per_s']:.3f} | {r['ratio']:.2f}× | {split['physics_ms']:.1f} |"
            f" {split['render_ms']:.1f} | {split['policy_ms']:.1f} | {fmt(r['count'])} | {r['z_vs_first']:+.2f} |"
        )
    return f"""## Evaluation engine: environments per worker in lockstep

π0 = `{result["policy"]}` on {len(result["views"])} views × {result["rollouts"]} rollouts (the same scenes for every N),
one worker process on one core, {result["repeats"]} alternating repeats (best shown; start-up included).
Per-step split in ms per rollout-step; the policy's batched call is shared among the slots it served.

| envs N | rollouts/s | vs N = 1 | physics | render | policy | successes | z vs N = 1 |
|---:|---:|---:|---:|---:|---:|---|---:|
{chr(10).join(rows)}

Reproduce: `{command}` (writes `benchmarks/results/engine.json`).
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", default="runs/lift_bc0")
    parser.add_argument("--envs", default="1,4,8", help="environments per worker, the first is the baseline")
    parser.add_argument("--rollouts", type=int, default=4, help="per view")
    parser.add_argument("--horizon", type=int, help="steps per rollout (default: the task's)")
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    envs_list = [int(n) for n in args.envs.split(",")]
    if any(n < 1 for n in envs_list):
        raise SystemExit(f"--envs {args.envs}: every value must be at least 1")
    source = CheckpointPolicy(str(ROOT / args.policy))
    result = {
        "policy": args.policy,
        "views": [v.as_list() for v in THROUGHPUT_VIEWS],
        "rollouts": args.rollouts,
        "repeats": args.repeats,
        "envs": measure(source, envs_list, args.rollouts, args.horizon, args.repeats),
        "machine": machine(),
    }
    publish("engine", "engine.py", result, markdown, parser, args)


if __name__ == "__main__":
    main()
