"""Shared against per-view scenes: does the reported interval of success over Θ cover its spread over seeds?

For each π0 given, success over the Lift table's 26-view subset × 4 rollouts under evaluation seeds
0–7, once with shared scenes (rollout i starts from the same scene at every view, the protocol before
per-view scenes) and once with per-view scenes, at equal rollouts. Each (policy, design, seed) is one
unit, merged into the results file as it ends (so a killed run, started again, does only the rest,
also from a fresh clone with the committed file). ``--summary`` writes the table into docs/benchmarks/evaluation.md:
the spread of the eight means against the standard error and 95% interval each design reports.

    MUJOCO_GL=egl OMP_NUM_THREADS=1 .venv/bin/python experiments/scene_design/scene_design.py \\
        --policy bc=checkpoints/lift_bc_cpu_faces50 &
    MUJOCO_GL=egl OMP_NUM_THREADS=1 .venv/bin/python experiments/scene_design/scene_design.py \\
        --policy act=checkpoints/lift_act_cpu_faces50 &
    .venv/bin/python experiments/scene_design/scene_design.py --summary
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))  # _report.py
from _report import RESULTS, locked, machine, update_section
from vantage.evaluation import CheckpointPolicy, EvaluationProtocol, evaluate
from vantage.fileio import write_json
from vantage.intervals import SCENE_DESIGNS, over_views, wilson_interval
from vantage.pipeline.config import load_config

RESULT = RESULTS / "scene_design.json"
CONFIG = Path(__file__).resolve().parents[2] / "configs" / "lift_cpu_table1.yaml"
SEEDS = tuple(range(8))


def _stored() -> dict:
    return json.loads(RESULT.read_text()) if RESULT.exists() else {}


def _unit_name(policy: str, design: str, seed: int) -> str:
    return f"{policy}/{design}/seed{seed}"


def run_unit(name: str, path: str, design: str, seed: int, views, rollouts: int, envs: int) -> dict:
    """One evaluation of π0 over the views: per-rollout outcomes, mean and the design's interval."""
    started = time.perf_counter()
    ev = evaluate(
        CheckpointPolicy(path),
        views,
        EvaluationProtocol("Lift", rollouts=rollouts, seed=seed, scenes=design),
        envs=envs,
        progress=False,
        label=_unit_name(name, design, seed),
    )
    interval = ev.interval()
    return {
        "policy": path,
        "design": design,
        "seed": seed,
        "mean": ev.mean,
        "interval": interval.as_dict(),
        "successes": sum(c.successes for c in ev.cameras),
        "trials": sum(c.trials for c in ev.cameras),
        "outcomes": [[r["camera"], r["rollout"], int(r["success"])] for r in ev.rollouts],
        "wall_s": round(time.perf_counter() - started, 1),
    }


def measure(args: argparse.Namespace) -> None:
    cfg = load_config(CONFIG)
    views = cfg.evaluation.objective_views()
    index, count = (int(x) for x in args.shard.split("/"))
    policies = dict(p.split("=", 1) for p in args.policy)
    units = [(name, design, seed) for name in policies for seed in SEEDS for design in SCENE_DESIGNS]
    mine = [u for i, u in enumerate(units) if i % count == index]
    for name, design, seed in mine:
        key = _unit_name(name, design, seed)
        if key in _stored().get("units", {}):
            continue
        record = run_unit(name, policies[name], design, seed, views, cfg.evaluation.rollouts, args.envs)
        with locked(RESULT):
            stored = _stored()
            stored.setdefault("units", {})[key] = record
            stored["views"] = [v.as_list() for v in views]
            stored["rollouts"] = cfg.evaluation.rollouts
            stored["machine"] = machine()
            write_json(RESULT, stored)
        print(f"{key}: {record['successes']}/{record['trials']} in {record['wall_s']:.0f} s", flush=True)


def _interval(unit: dict) -> dict:
    """The unit's interval as the current code computes it from its kept outcomes."""
    outcomes: dict[int, dict[int, float]] = {}
    for camera, rollout, success in unit["outcomes"]:
        outcomes.setdefault(camera, {})[rollout] = float(success)
    return over_views(outcomes, unit["design"]).as_dict()


def spread(units: list[dict]) -> dict:
    """The seeds' means against what each seed's interval reports."""
    units = [{**u, "interval": _interval(u)} for u in units]
    means = [u["mean"] for u in units]
    centre = statistics.fmean(means)
    halves = [(u["interval"]["high"] - u["interval"]["low"]) / 2 for u in units]
    stderrs = [u["interval"]["stderr"] for u in units]
    half = statistics.fmean(halves)
    wilson = [(hi - lo) / 2 for lo, hi in (wilson_interval(u["mean"], u["trials"]) for u in units)]
    sd = statistics.stdev(means) if len(means) > 1 else math.nan
    return {
        "seeds": len(units),
        "means": means,
        "mean_of_means": centre,
        "sd_across_seeds": sd,
        "mean_reported_stderr": statistics.fmean(stderrs),
        "sd_over_stderr": sd / statistics.fmean(stderrs) if statistics.fmean(stderrs) > 0 else math.nan,
        "mean_half_width": half,
        "within_average_interval": sum(abs(m - centre) <= half for m in means),
        "intervals_covering_mean_of_means": sum(u["interval"]["low"] <= centre <= u["interval"]["high"] for u in units),
        "method": units[0]["interval"]["method"],
        # what the protocol before scene designs reported for the same rollouts: Wilson on the pooled count
        "wilson_mean_half_width": statistics.fmean(wilson),
        "within_wilson": sum(abs(m - centre) <= statistics.fmean(wilson) for m in means),
    }


def summary() -> str:
    stored = _stored()
    groups: dict[tuple[str, str], list[dict]] = {}
    for key, unit in stored.get("units", {}).items():
        name = key.split("/")[0]
        groups.setdefault((name, unit["design"]), []).append(unit)
    rows = []
    summaries = {}
    for (name, design), units in sorted(groups.items()):
        units.sort(key=lambda u: u["seed"])
        s = spread(units)
        summaries[f"{name}/{design}"] = s
        rows.append(
            f"| {name} | {design} | {s['seeds']} | {100 * s['mean_of_means']:.1f} | {100 * s['sd_across_seeds']:.1f} "
            f"| {100 * s['mean_reported_stderr']:.1f} | {s['sd_over_stderr']:.2f} | ±{100 * s['mean_half_width']:.1f} "
            f"| {s['within_average_interval']}/{s['seeds']} | {s['intervals_covering_mean_of_means']}/{s['seeds']} "
            f"| {s['method']} | ±{100 * s['wilson_mean_half_width']:.1f}, {s['within_wilson']}/{s['seeds']} |"
        )
    stored["summary"] = summaries
    write_json(RESULT, stored)
    n_views, rollouts = len(stored.get("views", [])), stored.get("rollouts")
    return "\n".join(
        [
            "## Evaluation: shared against per-view scenes (the interval against the spread over seeds)",
            "",
            f"Success over the Lift table's {n_views}-view subset × {rollouts} rollouts, evaluation seeds 0–7, the",
            "same rollouts under each design: shared scenes (rollout i starts from the same scene at every view,",
            "the protocol before per-view scenes) and per-view scenes (a scene of its own per view and rollout).",
            "Each design reports its own interval (`vantage.intervals`): Wilson on the pooled count for",
            "per-view scenes, Student's t over the scene means (floored at the binomial s.e.) for shared ones.",
            "Percentages; *within*: seeds whose mean lies within the mean of means ± the average reported",
            "half-width; *covering*: seeds whose interval holds the mean of means. The last column is what",
            "the protocol before scene designs reported for the same rollouts (Wilson on the 104 pooled, as if",
            "independent).",
            "",
            "| π0 | scenes | seeds | mean of means | s.d. over seeds | mean reported s.e. | s.d. / s.e. "
            "| mean half-width | within | covering | interval | Wilson as before: half-width, within |",
            "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---|---|",
            *rows,
            "",
            "Reproduce: the commands at the top of `experiments/scene_design/scene_design.py` (results in "
            "`benchmarks/results/scene_design.json`, every rollout's outcome kept).",
        ]
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", action="append", default=[], help="name=checkpoint folder; repeatable")
    parser.add_argument("--shard", default="0/1", help="i/k: this process runs every k-th unit from the i-th")
    parser.add_argument("--envs", type=int, default=8, help="environments in lockstep")
    parser.add_argument("--summary", action="store_true", help="write the table into docs/benchmarks/evaluation.md")
    args = parser.parse_args()
    if args.summary:
        update_section("scene_design", summary())
        return
    measure(args)


if __name__ == "__main__":
    main()
