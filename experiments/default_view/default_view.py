"""The default view with enough rollouts to see a few points: π0 and each selection of a finished run.

A run's tables give the default view ``final_rollouts`` rollouts (4 on the CPU configs), too few to tell
whether a fine-tune kept π0's own view. This evaluates π0 and every strategy's selected fine-tune of a
finished run at (0, 0) with ``--rollouts`` rollouts on the run's held-out scene seed, as
``evaluation.final_default_rollouts: N`` would (the same keyed job in the same run folder, so such a
run reuses it, and a killed evaluation goes on from its finished rollouts), and reports each count with
its 95% Wilson interval and each selection's difference from π0 with Newcombe's interval (the hybrid
score interval for a difference of two independent proportions, Newcombe 1998, method 10).

    .venv/bin/python experiments/default_view/default_view.py [--config configs/lift_cpu_sets.yaml] \\
        [--out runs/lift_cpu_table1]
        [--rollouts 50] [--name lift_sets]
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))  # _report.py
from _report import RESULTS, ROOT, machine, reproduce_command, update_section
from vantage.execution import make_executor
from vantage.fileio import write_json
from vantage.pipeline.config import load_config
from vantage.pipeline.jobs import EvaluationJob, execute
from vantage.pipeline.results import wilson_interval
from vantage.pipeline.run_results import load_results
from vantage.viewpoints import DEFAULT_VIEW


def newcombe_difference(s1: int, n1: int, s2: int, n2: int) -> tuple[float, float, float]:
    """p1 − p2 and its 95% interval from the two Wilson intervals (Newcombe's method 10)."""
    p1, p2 = s1 / n1, s2 / n2
    (l1, u1), (l2, u2) = wilson_interval(p1, n1), wilson_interval(p2, n2)
    d = p1 - p2
    return d, d - math.sqrt((p1 - l1) ** 2 + (u2 - p2) ** 2), d + math.sqrt((u1 - p1) ** 2 + (p2 - l2) ** 2)


def selected_policies(run_dir: Path) -> dict[str, str]:
    """π0 and each strategy's selected fine-tune of a finished run, by column name."""
    results = load_results(run_dir)
    policies = {"base": str(Path(results.base.policy)) if results.base else None}
    policies |= {s.name: s.best.policy for s in results.strategies if s.best and s.best.policy}
    return {name: str(p if Path(p).is_absolute() else run_dir / p) for name, p in policies.items() if p}


def row(name: str, record: dict, base: dict | None) -> dict:
    """One column's count, interval and (for a selection) its difference from π0."""
    s, n = record["successes"], record["trials"]
    low, high = wilson_interval(s / n, n)
    out = {"name": name, "successes": s, "trials": n, "low": low, "high": high}
    if base is not None and name != "base":
        d, dl, dh = newcombe_difference(s, n, base["successes"], base["trials"])
        out |= {"minus_base": d, "minus_base_low": dl, "minus_base_high": dh}
    return out


def markdown_table(rows: list[dict]) -> str:
    lines = ["| column | default view | 95% interval | minus π0, points [95% interval] |", "|---|---:|---|---|"]
    for r in rows:
        diff = "—"
        if "minus_base" in r:
            diff = f"{100 * r['minus_base']:+.1f} [{100 * r['minus_base_low']:+.1f}, {100 * r['minus_base_high']:+.1f}]"
        cells = f"{r['successes']}/{r['trials']} = {100 * r['successes'] / r['trials']:.0f}%"
        lines.append(f"| {r['name']} | {cells} | [{100 * r['low']:.0f}, {100 * r['high']:.0f}] | {diff} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="configs/lift_cpu_sets.yaml")
    parser.add_argument("--out", default="runs/lift_cpu_table1", help="the finished run's folder")
    parser.add_argument("--rollouts", type=int, default=50)
    parser.add_argument("--name", default="lift_sets", help="names the results file and benchmark-page section")
    args = parser.parse_args()
    if args.rollouts < 1:
        raise SystemExit(f"--rollouts {args.rollouts}: give at least 1")
    cfg = load_config(ROOT / args.config)
    run_dir = (ROOT / args.out).resolve()
    if not (run_dir / "results.json").is_file():
        raise SystemExit(f"{args.out}: no results.json: finish the run first (vantage run … --resume)")
    policies = selected_policies(run_dir)
    seed = cfg.evaluation.final_scene_seed()
    distinct = sorted(set(policies.values()))
    jobs = [
        EvaluationJob(cfg, str(run_dir), p, (DEFAULT_VIEW,), args.rollouts, seed, work_kind="measure") for p in distinct
    ]
    records: dict[str, dict] = {}
    with make_executor(cfg.execution) as executor:
        for outcome in executor.run(execute, jobs):
            if not outcome.ok:
                raise SystemExit(f"evaluating {jobs[outcome.index].policy}: {outcome.error}")
            records[jobs[outcome.index].policy] = outcome.value[0]
    base = records.get(policies.get("base", ""))
    rows = [row(name, records[p], base) for name, p in policies.items()]
    write_json(
        RESULTS / f"default_view_{args.name}.json",
        {"config": args.config, "rollouts": args.rollouts, "seed": seed, "rows": rows, "machine": machine()},
    )
    markdown = f"""## The default view, {args.rollouts} rollouts: does a fine-tune keep π0's own view? (`{args.name}`)

`{reproduce_command("default_view.py", parser, args)}`: π0 and each column's selected fine-tune of
`{args.out}` at (0, 0), {args.rollouts} rollouts on the held-out scenes (seed {seed}); 95% Wilson intervals,
and each selection minus π0 with Newcombe's interval for a difference of two proportions.

{markdown_table(rows)}
"""
    update_section(f"default_view_{args.name}", markdown)
    print(markdown)


if __name__ == "__main__":
    main()
