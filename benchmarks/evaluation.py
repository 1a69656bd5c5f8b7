"""Evaluation throughput (1 vs 2 workers, per-step cost split) and the Base column of Table 1 for Lift.

1. Throughput: π0 evaluated on 4 views × R rollouts of a fixed horizon with 1 worker and with
   2 workers, alternately; rollouts/s, their ratio, and the per-step split (physics, render, policy).
2. Base column (the paper's Table 1, π0 = BC with the cpu preset): success at the default view,
   over grid67, and under the six moving-camera reference paths.

    .venv/bin/python benchmarks/evaluation.py [--policy runs/lift_bc0] [--grid-rollouts 2] [--default-rollouts 50]
"""

from __future__ import annotations

import argparse
import json
import time

from _report import RESULTS, ROOT, machine, reproduce_command, update_section
from vantage.evaluation import CheckpointPolicy, EvaluationProtocol, evaluate
from vantage.fileio import write_json
from vantage.viewpoints import REFERENCE_PATHS, Viewpoint, grid67

THROUGHPUT_VIEWS = [Viewpoint(0, 0), Viewpoint(30, 15), Viewpoint(-45, -30), Viewpoint(60, 45)]


def throughput(source: CheckpointPolicy, rollouts: int, horizon: int, repeats: int) -> dict:
    rates: dict[int, list[float]] = {1: [], 2: []}  # worker start-up (imports, policy load) included
    split = None
    for _ in range(repeats):
        for workers in (1, 2):
            start = time.perf_counter()
            result = evaluate(
                source,
                THROUGHPUT_VIEWS,
                EvaluationProtocol("Lift", rollouts=rollouts, horizon=horizon),
                workers=workers,
                progress=False,
            )
            rates[workers].append(len(THROUGHPUT_VIEWS) * rollouts / (time.perf_counter() - start))
            if workers == 1:
                split = result.step_seconds
    best = {w: max(v) for w, v in rates.items()}
    return {
        "views": [v.as_list() for v in THROUGHPUT_VIEWS],
        "rollouts_per_view": rollouts,
        "horizon": horizon,
        "rollouts_per_s": best,
        "all_rollouts_per_s": rates,
        "ratio": best[2] / best[1],
        "step_ms_1_worker": split,
    }


def base_column(source: CheckpointPolicy, default_rollouts: int, grid_rollouts: int, path_rollouts: int) -> dict:
    default = evaluate(
        source, [Viewpoint(0, 0)], EvaluationProtocol("Lift", rollouts=default_rollouts), workers=2, label="default"
    )
    over = evaluate(source, grid67(), EvaluationProtocol("Lift", rollouts=grid_rollouts), workers=2, label="grid67")
    moving = evaluate(
        source, list(REFERENCE_PATHS), EvaluationProtocol("Lift", rollouts=path_rollouts), workers=2, label="paths"
    )

    def summary(result) -> dict:
        return {"mean": result.mean, "stderr": result.stderr, "cameras": [c.as_dict() for c in result.cameras]}

    return {"default": summary(default), "grid67": summary(over), "dynamic": summary(moving)}


def markdown(result: dict, command: str) -> str:
    t, b = result["throughput"], result["base"]
    split = t["step_ms_1_worker"]

    def pct(part: dict) -> str:
        return f"{100 * part['mean']:.1f}% ± {100 * 1.96 * part['stderr']:.1f}"

    return f"""## Evaluation: throughput and the Base column of Table 1 (Lift, BC cpu preset)

**Throughput** — π0 on {len(t["views"])} views × {t["rollouts_per_view"]} rollouts of {t["horizon"]} steps,
1 and 2 worker processes (start-up included): **{t["rollouts_per_s"]["1"]:.2f} rollouts/s
with 1 worker, {t["rollouts_per_s"]["2"]:.2f} with 2 workers, ratio {t["ratio"]:.2f}×** (target ≥ 1.7×).
Per control step with 1 worker: physics {split["physics_ms"]:.1f} ms, render {split["render_ms"]:.1f} ms,
policy {split["policy_ms"]:.1f} ms.

**Base column** (π0 = `{result["policy"]}`: BC, `cpu` preset, the capability run above;
95% intervals from the binomial standard error):

| camera | this machine | rollouts |
|---|---:|---:|
| default view (0, 0) | {pct(b["default"])} | {b["default"]["cameras"][0]["trials"]} |
| over Θ (grid67) | {pct(b["grid67"])} | {result["grid_rollouts"]} per view × 67 |
| dynamic (6 reference paths) | {pct(b["dynamic"])} | {result["path_rollouts"]} per path × 6 |

The paper's Base column for Lift is measured on its own robomimic datasets and policies; these numbers
are this project's CPU-scale reproduction and are not expected to match it.

Reproduce: `{command}` (writes `benchmarks/results/evaluation.json`).
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", default="runs/lift_bc0")
    parser.add_argument("--default-rollouts", type=int, default=50)
    parser.add_argument("--grid-rollouts", type=int, default=2)
    parser.add_argument("--path-rollouts", type=int, default=5)
    parser.add_argument("--throughput-rollouts", type=int, default=8)
    parser.add_argument("--throughput-horizon", type=int, default=100)
    parser.add_argument("--keep-base", action="store_true", help="reuse the Base column of the last results file")
    args = parser.parse_args()
    source = CheckpointPolicy(str(ROOT / args.policy))
    previous = json.loads((RESULTS / "evaluation.json").read_text()) if args.keep_base else None
    if previous is not None and previous["policy"] != args.policy:
        raise SystemExit(f"--keep-base: the saved Base column is of {previous['policy']}, not {args.policy}")
    result = {
        "policy": args.policy,
        "grid_rollouts": previous["grid_rollouts"] if previous else args.grid_rollouts,
        "path_rollouts": previous["path_rollouts"] if previous else args.path_rollouts,
        "throughput": throughput(source, args.throughput_rollouts, args.throughput_horizon, repeats=1),
        "base": previous["base"]
        if previous
        else base_column(source, args.default_rollouts, args.grid_rollouts, args.path_rollouts),
        "machine": machine(),
    }
    write_json(RESULTS / "evaluation.json", result)
    reread = json.loads((RESULTS / "evaluation.json").read_text())  # worker counts become string keys
    command = reproduce_command("evaluation.py", parser, args)
    update_section("evaluation", markdown(reread, command))
    print(markdown(reread, command))


if __name__ == "__main__":
    main()
