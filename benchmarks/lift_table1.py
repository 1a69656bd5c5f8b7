"""The paper's Lift results at CPU scale: Table 1 (base, grid, standard, vantage) and Table 2 (VR-1, VR-8).

Runs (or resumes: the study stores and content-addressed artifacts make it safe to stop and rerun)
``vantage run configs/lift_cpu_table1.yaml`` in ``runs/lift_cpu_table1``, then writes the tables next
to the paper's Lift/BC numbers into BENCHMARKS.md, the results into benchmarks/results/, and the
report's figures into docs/lift_cpu/.

    .venv/bin/python benchmarks/lift_table1.py [--config configs/lift_cpu_table1.yaml] [--out runs/lift_cpu_table1]
"""

from __future__ import annotations

import argparse
import shutil
import time

from _report import RESULTS, ROOT, machine, reproduce_command, update_section
from vantage.fileio import write_json
from vantage.pipeline.artifacts import RunDir
from vantage.pipeline.config import RunConfig, load_config
from vantage.pipeline.run import run_pipeline
from vantage.pipeline.run_results import EvaluationSummary, RunResults
from vantage.report import tables_markdown

DOCS = ROOT / "docs" / "lift_cpu"

#: The paper's Table 1, Lift with BC (success %, robomimic datasets, 67 views x 10 rollouts, GPU scale).
PAPER_LIFT_BC = {
    "default view": {"base": 100.0, "grid": 100.0, "standard": 100.0, "vantage": 100.0},
    "over Θ": {"base": 6.90, "grid": 9.18, "standard": 23.15, "vantage": 23.50},
    "dynamic": {"base": 91.66, "grid": 93.33, "standard": 100.0, "vantage": 100.0},
}


def paper_table() -> str:
    cols = ["base", "grid", "standard", "vantage"]
    lines = ["| paper, Lift BC | " + " | ".join(cols) + " |", "|---|" + "---|" * len(cols)]
    for row, cells in PAPER_LIFT_BC.items():
        lines.append(f"| {row} | " + " | ".join(f"{cells[c]:.1f}" for c in cols) + " |")
    return "\n".join(lines)


def compute_minutes(results: RunResults) -> dict[str, float]:
    """Minutes of work by kind, summed over processes (they run side by side), over every sitting:
    the run's own work summary (``results.work``, from the run folder's work log)."""
    return {kind: round(entry.seconds / 60, 1) for kind, entry in results.work.items()}


def held_out(ev: EvaluationSummary) -> str:
    """How the final evaluation's scenes relate to the objective's."""
    seed = ev.seed if ev.final_seed is None else ev.final_seed
    if seed == ev.seed:
        return f"the objective's own scenes (seed {seed}: a selection's over-Θ cell is its search score)"
    return f"held-out scenes (seed {seed})"


def wall_note(results: RunResults) -> str:
    """The wall time of the recorded sittings (a killed sitting has no end, so it is only counted)."""
    sittings = results.sittings
    done = [s["wall_seconds"] for s in sittings if s.get("wall_seconds") is not None]
    killed = len(sittings) - len(done)
    text = f"wall time {sum(done) / 60:.0f} min over {len(done)} recorded sitting(s)"
    return text + (f", plus {killed} interrupted one(s) of unknown length" if killed else "")


def reused_note(minutes: dict[str, float]) -> str:
    """Say which inputs the run found by key instead of making (so their cost is not in the sum)."""
    missing = [name for kind, name in (("demos", "the demonstrations"), ("train", "π0")) if kind not in minutes]
    if not missing:
        return ""
    return f" {' and '.join(missing).capitalize()} were found by key, made earlier by the same job (see Policies)."


def run_parser(description: str, config: str) -> argparse.ArgumentParser:
    """The command line of a benchmark that runs (or resumes) one config in the Lift table's run folder."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--config", default=config)
    parser.add_argument("--out", default="runs/lift_cpu_table1")
    return parser


def resume_run(args: argparse.Namespace) -> tuple[RunConfig, RunDir, RunResults, float]:
    """Run or resume ``args.config`` in ``args.out``: its config, folder, results and this sitting's minutes."""
    cfg = load_config(ROOT / args.config)
    run = RunDir(ROOT / args.out)
    started = time.perf_counter()
    results = run_pipeline(cfg, run.root, resume=True)
    return cfg, run, results, (time.perf_counter() - started) / 60


def main() -> None:
    parser = run_parser(__doc__.splitlines()[0], "configs/lift_cpu_table1.yaml")
    args = parser.parse_args()
    cfg, run, results, wall_min = resume_run(args)
    minutes = compute_minutes(results)
    DOCS.mkdir(parents=True, exist_ok=True)
    figures = sorted(run.report.glob("*.png"))
    for png in figures:
        shutil.copyfile(png, DOCS / png.name)
    summary = {
        "config": args.config,
        "tables": results.tables.as_json(),
        "selected": {s.name: s.best.as_json() if s.best else None for s in results.strategies},
        "last_sitting_wall_min": round(wall_min, 1),
        "compute_min_by_kind": minutes,
        "started": results.created,
        "finished": results.finished,
        "machine": machine(),
    }
    write_json(RESULTS / "lift_table1.json", summary)
    selected = "; ".join(
        f"{s.name}: {[list(v) for v in s.best.views]} ({s.best.successes}/{s.best.trials})"
        for s in results.strategies
        if s.best
    )
    work = ", ".join(f"{k} {v:.0f} min" for k, v in minutes.items())
    ev = results.evaluation
    default_rollouts = ev.final_default_rollouts or ev.final_rollouts
    markdown = f"""## Lift at CPU scale: the paper's Table 1 and Table 2 (BC, `cpu` preset)

`{reproduce_command("lift_table1.py", parser, args)}` = `vantage run {args.config} --out {args.out} --resume`:
{cfg.demos.episodes} scripted demos, π0 = BC `cpu` preset on D0, every fine-tune from π0 on D0 ∪ Dθ
({cfg.finetune_settings().describe()}); budget {cfg.study.n_init} initial views + {cfg.study.rounds} rounds of
{cfg.study.q} for grid, standard and vantage, over the config's 21 candidate mounts; VR-1 and VR-8 are one
fine-tune each on 1 or 8 random mounts. Every strategy shares π0, the demonstrations and the evaluation seeds.
Objective (what the search maximizes): {len(ev.views)} views of grid67 (listed in the config) ×
{ev.rollouts} rollouts, scene seed {ev.seed}. The tables re-evaluate π0 and each selection on
{held_out(ev)}: "over Θ" = the same {len(ev.final_views)} views × {ev.final_rollouts} rollouts,
"dynamic" = the six moving-camera paths × {ev.final_rollouts}, "default view" = (0, 0) × {default_rollouts}.
Cells: success % (mean over cameras) [95% Wilson interval]; the default-view cell is {default_rollouts}
rollouts{", so its interval is wide" if default_rollouts < 10 else ""}.
Run {results.created} → {results.finished}; {wall_note(results)}. Work done in this run folder,
summed over worker processes: {work}.{reused_note(minutes)}

{tables_markdown(results)}

Selected views (best observed): {selected}.

{paper_table()}

The paper measures on robomimic's human datasets with 67 views × 10 rollouts and 50 fine-tune epochs on a
GPU; these numbers are from scripted demonstrations and a small CPU budget, so compare the ordering of
the columns, not the values.

![success over Θ](docs/lift_cpu/success_map.png)
![views chosen](docs/lift_cpu/bo_progression.png)
![convergence](docs/lift_cpu/convergence.png)
"""
    update_section("lift_table1", markdown)
    print(markdown)


if __name__ == "__main__":
    main()
