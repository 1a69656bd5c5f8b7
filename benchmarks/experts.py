"""Scripted-expert success: seeded episodes per task (scene seeds 0..N-1), state only (no images).

Reported per task: episodes attempted, successes, success rate, mean length (steps) of the
successful episodes, and wall seconds. Results go to ``benchmarks/results/experts.json``; a
markdown table is printed (BENCHMARKS.md is left alone).

    .venv/bin/python benchmarks/experts.py [--episodes 50] [--tasks Lift PickPlaceCan NutAssemblySquare]
"""

from __future__ import annotations

import argparse
import statistics
import time

from _report import RESULTS, machine
from vantage.fileio import write_json
from vantage.sim.env import ViewpointEnv
from vantage.sim.experts import EXPERTS, make_expert, run_expert_episode


def measure(task: str, episodes: int) -> dict:
    start = time.perf_counter()
    env = ViewpointEnv(task, seed=0, images=False)
    expert = make_expert(task)
    lengths, failed = [], []
    for seed in range(episodes):
        record = run_expert_episode(env, expert, seed)
        if record.success:
            lengths.append(record.num_samples)
        else:
            failed.append(seed)
        print(f"{task} seed {seed}: {'ok' if record.success else 'FAILED'} in {record.num_samples} steps", flush=True)
    env.close()
    return {
        "task": task,
        "attempted": episodes,
        "successes": len(lengths),
        "rate": len(lengths) / episodes if episodes else 0.0,
        "mean_steps": statistics.fmean(lengths) if lengths else None,
        "max_steps": max(lengths) if lengths else None,
        "horizon": env.task.horizon,
        "failed_seeds": failed,
        "wall_s": round(time.perf_counter() - start, 1),
    }


def table(rows: list[dict]) -> str:
    lines = [
        "| task | successes | rate | mean steps (successes) | max steps | horizon | wall s |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        mean = "–" if r["mean_steps"] is None else f"{r['mean_steps']:.0f}"
        lines.append(
            f"| {r['task']} | {r['successes']}/{r['attempted']} | {100 * r['rate']:.0f}% | {mean} "
            f"| {r['max_steps'] or '–'} | {r['horizon']} | {r['wall_s']:.0f} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--tasks", nargs="+", default=list(EXPERTS), choices=list(EXPERTS))
    args = parser.parse_args()
    rows = [measure(task, args.episodes) for task in args.tasks]
    write_json(
        RESULTS / "experts.json",
        {"machine": machine(), "episodes": args.episodes, "seeds": f"0..{args.episodes - 1}", "tasks": rows},
    )
    print(table(rows))


if __name__ == "__main__":
    main()
