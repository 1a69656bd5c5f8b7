"""The evaluation engine: rollouts per CPU-second for N environments per worker, a render profile and a control path.

An arm is ``N:profile[:control[:workers]]``: N environments per worker in lockstep, the cameras drawing
with that render profile, the control substeps between actions run by robosuite's own controller
(``robosuite``) or by the lean path (``lean``, the default; bit-identical physics), in one worker
process (the default) or several. The first arm is the baseline, by default the old path (one
environment, robosuite's full meshes, robosuite's control). The same policy, views, scenes and
horizon for every arm; each arm runs
``--repeats`` times, the arms alternating so that a busy spell of the shared machine falls on all of
them. Reported per arm: rollouts per CPU-second of the process and of its worker processes, all
their threads counted (the best repeat, start-up included; CPU time, unlike wall time, does not count
the spells a busy host gives the core to someone else), its ratio to the baseline and the ratio of
the medians over the repeats, rollouts per second of wall time (what more workers buy), the per-step
cost split (physics, render, policy; the policy's
time per rollout-step, a batched call shared among the slots it served), and the success count with
a two-proportion z against the baseline (the same scenes: counts may differ where batched
inference's rounding, or a profile's slightly different pixels, changes an outcome).

    .venv/bin/python benchmarks/engine.py [--policy runs/lift_bc0] [--arms 1:full:robosuite,8:faces50,8:faces50:lean:2]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from dataclasses import dataclass
from typing import Any

from _report import ROOT, fmt, machine, publish, two_proportion_z
from evaluation import THROUGHPUT_VIEWS
from vantage.evaluation import CheckpointPolicy, EvaluationProtocol, evaluate
from vantage.sim.meshes import RENDER_PROFILES
from vantage.training import load_policy

CONTROLS = ("robosuite", "lean")


@dataclass(frozen=True)
class DrawnWith(CheckpointPolicy):
    """A checkpoint evaluated with a render profile other than its training images' (a speed measurement:
    ``vantage evaluate`` refuses that, since the policy then sees images a little unlike its own)."""

    profile: str = "full"

    @property
    def render_profile(self) -> str:
        return self.profile

    def build(self, env: Any) -> Any:
        return load_policy(self.path, self.device)[0]


Arm = tuple[int, str, str, int]  # environments per worker, render profile, control path, worker processes


def cpu_seconds_so_far() -> float:
    """CPU seconds of this process (all threads) and of its worker processes that have ended."""
    times = os.times()
    return time.process_time() + times.children_user + times.children_system


def one_run(source: CheckpointPolicy, arm: Arm, rollouts: int, horizon: int | None) -> dict:
    envs, profile, control, workers = arm
    drawn = DrawnWith(source.path, source.device, profile=profile)
    started, cpu_started = time.perf_counter(), cpu_seconds_so_far()
    result = evaluate(
        drawn,
        THROUGHPUT_VIEWS,
        EvaluationProtocol("Lift", rollouts=rollouts, horizon=horizon, control=control),
        workers=workers,
        envs=envs,
        progress=False,
    )
    seconds, cpu_seconds = time.perf_counter() - started, cpu_seconds_so_far() - cpu_started
    count = {"successes": sum(c.successes for c in result.cameras), "trials": sum(c.trials for c in result.cameras)}
    steps = sum(r["steps"] for r in result.rollouts)
    return {
        "rollouts_per_cpu_s": count["trials"] / cpu_seconds,
        "rollouts_per_s": count["trials"] / seconds,
        "steps": steps,
        "count": count,
        # the rest of a rollout-step's CPU time: start-up, resets, the evaluator's own loop
        "split": {**result.step_seconds, "other_ms": cpu_seconds * 1000 / steps - sum(result.step_seconds.values())},
    }


def measure(source: CheckpointPolicy, arms: list[Arm], rollouts: int, horizon: int | None, repeats: int) -> dict:
    runs: dict[Arm, list[dict]] = {arm: [] for arm in arms}
    for _ in range(repeats):
        for arm in arms:
            runs[arm].append(one_run(source, arm, rollouts, horizon))
    best = {arm: max(runs[arm], key=lambda r: r["rollouts_per_cpu_s"]) for arm in arms}
    median = {arm: statistics.median(r["rollouts_per_cpu_s"] for r in runs[arm]) for arm in arms}
    base = best[arms[0]]
    rows = {}
    for arm in arms:
        n, profile, control, workers = arm
        r = best[arm]
        rows[f"{n}:{profile}:{control}" + (f":{workers}" if workers > 1 else "")] = {
            "envs": n,
            "profile": profile,
            "control": control,
            "workers": workers,
            "rollouts_per_cpu_s": r["rollouts_per_cpu_s"],
            "all_rollouts_per_cpu_s": [run["rollouts_per_cpu_s"] for run in runs[arm]],
            "rollouts_per_s": r["rollouts_per_s"],
            "all_rollouts_per_s": [run["rollouts_per_s"] for run in runs[arm]],
            "ratio": r["rollouts_per_cpu_s"] / base["rollouts_per_cpu_s"],
            "median_ratio": median[arm] / median[arms[0]],
            "split_ms": r["split"],
            "count": r["count"],
            "z_vs_first": two_proportion_z(r["count"], base["count"]),
            "counts_identical_across_repeats": len({str(run["count"]) for run in runs[arm]}) == 1,
        }
    return rows


def markdown(result: dict, command: str) -> str:
    rows = []
    for r in result["arms"].values():
        split = r["split_ms"]
        rows.append(
            f"| {r['envs']} | `{r['profile']}` | {r.get('control', 'robosuite')} | {r.get('workers', 1)} |"
            f" {r['rollouts_per_cpu_s']:.3f} |"
            f" {r['ratio']:.2f}× | {r['median_ratio']:.2f}× | {r['rollouts_per_s']:.3f} |"
            f" {split['physics_ms']:.1f} | {split['render_ms']:.1f} | {split['policy_ms']:.1f} |"
            f" {split['other_ms']:.1f} |"
            f" {fmt(r['count'])} | {r['z_vs_first']:+.2f} |"
        )
    section = result.get("section", "engine")
    title = "Evaluation engine: environments per worker in lockstep, render profiles, control path"
    if section != "engine":
        title += f" (`--section {section}`)"
    return f"""## {title}

π0 = `{result["policy"]}` on {len(result["views"])} views × {result["rollouts"]} rollouts (the same scenes for
every arm), N environments in lockstep in each of W worker processes, {result["repeats"]} alternating repeats
(start-up included). Rollouts per CPU-second of the process and its worker processes (all their threads,
the renderer's included): the best repeat, its ratio to the baseline's best, and the ratio of the medians;
rollouts per second of wall time of that best repeat.
The first row is the baseline. Per-step split (of the best repeat) in ms per rollout-step: physics, render
and policy in wall time (the policy's batched call shared among the slots it served), other the rest of
the CPU time (start-up, resets, the evaluator's loop).

| N | profile | control | W | per CPU-s | vs base | medians | wall/s | physics | render | policy | other | success | z |
|---:|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|
{chr(10).join(rows)}

Reproduce: `{command}` (writes `benchmarks/results/{result["section"]}.json`).
"""


def parse_arm(text: str) -> Arm:
    parts = text.split(":")
    defaults = ["", "", "lean", "1"]  # control and workers may be left out
    envs, profile, control, workers = [*parts, *defaults[len(parts) :]] if 2 <= len(parts) <= 4 else defaults
    valid = envs.isdigit() and int(envs) >= 1 and workers.isdigit() and int(workers) >= 1
    if not valid or profile not in RENDER_PROFILES or control not in CONTROLS:
        raise SystemExit(
            f"--arms {text!r}: write N:profile[:control[:workers]], N and workers ≥ 1, profile one of"
            f" {', '.join(RENDER_PROFILES)}, control one of {', '.join(CONTROLS)}"
        )
    return int(envs), profile, control, int(workers)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", default="runs/lift_bc0")
    parser.add_argument(
        "--arms",
        default="1:full:robosuite,1:full,8:faces50:robosuite,8:faces50",
        help="N:profile[:control[:workers]] arms (lean control and 1 worker unless given), the first is the baseline",
    )
    parser.add_argument("--rollouts", type=int, default=4, help="per view")
    parser.add_argument("--horizon", type=int, help="steps per rollout (default: the task's)")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--section", default="engine", help="docs/benchmarks section (and results file) to write")
    args = parser.parse_args()
    arms = [parse_arm(text) for text in args.arms.split(",")]
    source = CheckpointPolicy(str(ROOT / args.policy))
    result = {
        "policy": args.policy,
        "views": [v.as_list() for v in THROUGHPUT_VIEWS],
        "rollouts": args.rollouts,
        "repeats": args.repeats,
        "arms": measure(source, arms, args.rollouts, args.horizon, args.repeats),
        "section": args.section,
        "machine": machine(),
    }
    publish(args.section, "engine.py", result, markdown, parser, args)


if __name__ == "__main__":
    main()
