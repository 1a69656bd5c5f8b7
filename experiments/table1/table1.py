"""The paper's Table 1 (base, grid, standard, vantage) and Table 2 (VR-1, VR-8) at CPU scale, for one task's config.

Runs (or resumes: the study stores and content-addressed artifacts make it safe to stop and rerun)
``vantage run CONFIG`` in ``runs/<config name>``, then writes the tables next to the paper's numbers
for the same task into docs/benchmarks/tasks.md (section ``<task>_table1``), the results into
``benchmarks/results/<task>_table1.json`` and the report's figures into ``docs/<task>_cpu/``.
``--summary`` runs nothing: it sets the three tasks' measured rows side by side with the paper's, from
the results files that exist (section ``tasks_table1``).

    .venv/bin/python experiments/table1/table1.py [--config configs/lift_cpu_table1.yaml] [--out runs/lift_cpu_table1]
    .venv/bin/python experiments/table1/table1.py --config configs/can_cpu_table1.yaml
    .venv/bin/python experiments/table1/table1.py --summary
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))  # _report.py
from _report import RESULTS, ROOT, machine, reproduce_command, update_section
from vantage.fileio import write_json
from vantage.pipeline.artifacts import RunDir
from vantage.pipeline.config import RunConfig, load_config
from vantage.pipeline.run import run_pipeline
from vantage.pipeline.run_results import EvaluationSummary, RunResults
from vantage.report import tables_markdown

#: the short name a task's results, section and figures go by
SHORT = {"Lift": "lift", "PickPlaceCan": "can", "NutAssemblySquare": "square"}
COLUMNS = ("base", "grid", "standard", "vantage")
ROWS = ("default view", "over Θ", "dynamic")
#: The paper's Table 1 (success %, robomimic datasets, 67 views × 10 rollouts, GPU scale): task -> family ->
#: the rows of ROWS, each the base, grid, standard and vantage columns.
_PAPER_ROWS: dict[str, dict[str, tuple[tuple[float, float, float, float], ...]]] = {
    "Lift": {
        "BC": ((100, 100, 100, 100), (6.90, 9.18, 23.15, 23.50), (91.66, 93.33, 100, 100)),
        "Diffusion": ((100, 100, 100, 100), (50.40, 58.57, 65.82, 66.10), (98.33, 100, 100, 100)),
        "BCT": ((100, 100, 100, 100), (6.71, 10.12, 10.12, 10.44), (91.66, 97.33, 97.33, 98.12)),
    },
    "PickPlaceCan": {
        "BC": ((70, 70, 70, 70), (0.80, 1.04, 2.53, 3.90), (3.00, 4.23, 7.66, 9.88)),
        "Diffusion": ((90, 90, 90, 90), (37.01, 22.09, 66.11, 83.20), (88.33, 71.54, 92.33, 97.16)),
        "BCT": ((90, 90, 90, 90), (1.69, 1.70, 1.94, 1.94), (13.33, 16.17, 18.04, 18.04)),
    },
    "NutAssemblySquare": {
        "BC": ((30, 20, 30, 20), (0.24, 0.61, 0.74, 1.00), (0, 0, 0, 0)),
        "Diffusion": ((60, 60, 60, 70), (2.38, 2.38, 12.08, 14.80), (8.33, 8.33, 40.0, 54.66)),
        "BCT": ((50, 50, 60, 60), (0.74, 1.49, 1.49, 1.49), (0, 0.51, 0.51, 0.51)),
    },
}
#: the same, each family's rows by name: task -> family -> row -> columns
PAPER_TABLE1 = {
    task: {family: dict(zip(ROWS, rows, strict=True)) for family, rows in groups.items()}
    for task, groups in _PAPER_ROWS.items()
}
#: our family -> the paper's column group of the same family (ACT and BC-RNN have none in Table 1)
PAPER_FAMILY = {"bc": "BC", "diffusion": "Diffusion", "bc_transformer": "BCT"}


def paper_table(task: str, family: str) -> str:
    """The paper's Table 1 rows for ``task``: the family's own group, or every group if it has none."""
    groups = PAPER_TABLE1[task]
    shown = [PAPER_FAMILY[family]] if family in PAPER_FAMILY else list(groups)
    lines = [f"| paper, {task} | " + " | ".join(COLUMNS) + " |", "|---|" + "---|" * len(COLUMNS)]
    for group in shown:
        for row, cells in groups[group].items():
            lines.append(f"| {group}, {row} | " + " | ".join(f"{c:.1f}" for c in cells) + " |")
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
    text = f"Wall time {sum(done) / 60:.0f} min over {len(done)} recorded sitting(s)"
    return text + (f", plus {killed} interrupted one(s) of unknown length" if killed else "")


def reused_note(cfg: RunConfig, minutes: dict[str, float]) -> str:
    """Say which inputs the run did not make in its folder (so their cost is not in the sum): π0 given as a
    checkpoint, or the demonstrations or π0 found by key, made earlier by the same job."""
    note, found = "", []
    if "demos" not in minutes:
        found.append("The demonstrations")
    if cfg.policy.checkpoint:
        note = f" π0 is the config's checkpoint `{cfg.policy.checkpoint}`, trained outside this folder."
    elif "train" not in minutes:
        found.append("π0")
    if found:
        verb = "was" if len(found) == 1 else "were"
        note += f" {' and '.join(found)} {verb} found by key, made earlier by the same job (see Policies)."
    return note


def recorded_note(cfg: RunConfig) -> str:
    """Say where a run's single-view fine-tunes came from when it reads a recorded landscape."""
    if not cfg.study.recorded:
        return ""
    return (
        f" The searches' single-view fine-tunes were told from the recorded landscape `{cfg.study.recorded}`"
        " (`study.recorded`); those of its jobs that ran in this folder are in that sum. Only the fine-tunes"
        " on several views (VR-8) and final choices not found here were made for the table."
    )


def run_parser(description: str, config: str, out: str | None = "runs/lift_cpu_table1") -> argparse.ArgumentParser:
    """The command line of a benchmark that runs (or resumes) one config in a run folder (``out``;
    None: ``runs/<config name>``)."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--config", default=config)
    parser.add_argument("--out", default=out, help="the run folder (default: runs/<the config's name>)")
    parser.add_argument(
        "--only",
        help="run only these compare entries (comma-separated names); the others' finished work stays in the "
        "folder, so a later run without --only adds them",
    )
    return parser


def only_entries(cfg: RunConfig, only: str | None) -> RunConfig:
    """``cfg`` with only the compare entries named in ``only`` ("a,b"; all of them when None), in its order."""
    if only is None:
        return cfg
    names = [name.strip() for name in only.split(",") if name.strip()]
    if not cfg.compare:
        raise SystemExit(f"--only: {cfg.name} has no compare list to choose from: drop --only")
    known = [entry.name for entry in cfg.compare]
    unknown = [name for name in names if name not in known]
    if unknown or not names:
        missing = ", ".join(unknown) or "(none)"
        raise SystemExit(f"--only: no compare entry named {missing}: choose from {', '.join(known)}")
    return cfg.model_copy(update={"compare": [entry for entry in cfg.compare if entry.name in names]})


def resume_run(args: argparse.Namespace) -> tuple[RunConfig, RunDir, RunResults, float]:
    """Run or resume ``args.config`` in ``args.out``: its config, folder, results and this sitting's minutes."""
    cfg = only_entries(load_config(ROOT / args.config), getattr(args, "only", None))
    if args.out is None:
        args.out = f"runs/{cfg.name}"
    run = RunDir(ROOT / args.out)
    started = time.perf_counter()
    results = run_pipeline(cfg, run.root, resume=True)
    return cfg, run, results, (time.perf_counter() - started) / 60


def table_markdown(cfg: RunConfig, results: RunResults, command: str, config: str, out: str) -> str:
    """The task's section: how the run was made, its tables, its selections and the paper's numbers."""
    short = SHORT[cfg.task]
    minutes = compute_minutes(results)
    selected = "; ".join(
        f"{s.name}: {[list(v) for v in s.best.views]} ({s.best.successes}/{s.best.trials})"
        for s in results.strategies
        if s.best
    )
    work = ", ".join(f"{k} {v:.0f} min" for k, v in minutes.items())
    ev = results.evaluation
    default_rollouts = ev.final_default_rollouts or ev.final_rollouts
    candidates = len(cfg.study.optimizer.get("candidates") or []) or "continuous Θ"
    family = f"{cfg.policy.family} `{cfg.policy.preset}` preset"
    return f"""## {cfg.task} at CPU scale: the paper's Table 1 and Table 2 ({family})

`{command}` = `vantage run {config} --out {out} --resume`:
{cfg.demos.episodes} scripted demos, π0 = {family} on D0, every fine-tune from π0 on D0 ∪ Dθ
({cfg.finetune_settings().describe()}); budget {cfg.study.n_init} initial views + {cfg.study.rounds} rounds of
{cfg.study.q} for grid, standard and vantage, over the config's {candidates} candidate mounts; VR-1 and VR-8 are one
fine-tune each on 1 or 8 random mounts. Every strategy shares π0, the demonstrations and the evaluation seeds.
Objective (what the search maximizes): {len(ev.views)} views of grid67 (listed in the config) ×
{ev.rollouts} rollouts, scene seed {ev.seed}. The tables re-evaluate π0 and each selection on
{held_out(ev)}: "over Θ" = the same {len(ev.final_views)} views × {ev.final_rollouts} rollouts,
"dynamic" = the six moving-camera paths × {ev.final_rollouts}, "default view" = (0, 0) × {default_rollouts}.
Cells: success % (mean over cameras) [95% Wilson interval]; the default-view cell is {default_rollouts}
rollouts{", so its interval is wide" if default_rollouts < 10 else ""}.
{wall_note(results)}. Work done in this run folder,
summed over worker processes: {work}.{reused_note(cfg, minutes)}{recorded_note(cfg)}

{tables_markdown(results)}

Selected views (best observed): {selected}.

{paper_table(cfg.task, cfg.policy.family)}

The paper measures on robomimic's human datasets with 67 views × 10 rollouts and 50 fine-tune epochs on a
GPU; these numbers are from scripted demonstrations and a small CPU budget, so compare the ordering of
the columns, not the values.

![success over Θ](docs/{short}_cpu/success_map.png)
![views chosen](docs/{short}_cpu/bo_progression.png)
![convergence](docs/{short}_cpu/convergence.png)
"""


def run_table(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    cfg, run, results, wall_min = resume_run(args)
    short = SHORT[cfg.task]
    docs = ROOT / "docs" / f"{short}_cpu"
    docs.mkdir(parents=True, exist_ok=True)
    for png in sorted(run.report.glob("*.png")):
        shutil.copyfile(png, docs / png.name)
    summary = {
        "config": args.config,
        "task": cfg.task,
        "family": cfg.policy.family,
        "tables": results.tables.as_json(),
        "selected": {s.name: s.best.as_json() if s.best else None for s in results.strategies},
        "last_sitting_wall_min": round(wall_min, 1),
        "compute_min_by_kind": compute_minutes(results),
        "started": results.created,
        "finished": results.finished,
        "machine": machine(),
    }
    write_json(RESULTS / f"{short}_table1.json", summary)
    command = reproduce_command("table1.py", parser, args)
    markdown = table_markdown(cfg, results, command, args.config, args.out)
    update_section(f"{short}_table1", markdown)
    print(markdown)


def measured_cell(table: dict, row: str, column: str) -> str:
    """One cell of a stored Table 1 as ``mean% [low, high]``, or a dash where the run has no such column."""
    if column not in table["columns"] or row not in table["rows"]:
        return "–"
    cell = table["cells"][table["rows"].index(row)][table["columns"].index(column)]
    return f"{100 * cell['mean']:.1f} [{100 * cell['low']:.0f}, {100 * cell['high']:.0f}]"


def summary_markdown(stored: dict[str, dict]) -> str:
    """The three tasks side by side: each measured row beside the paper's row for the same task and family."""
    lines = [
        "| task | camera | ours: " + " | ".join(COLUMNS) + " | paper (family): " + " / ".join(COLUMNS) + " |",
        "|---|---|" + "---|" * len(COLUMNS) + "---|",
    ]
    missing = []
    for task in SHORT:
        result = stored.get(task)
        if result is None:
            missing.append(task)
            continue
        family = result.get("family", "bc")
        group = PAPER_FAMILY.get(family, "BC")
        table = result["tables"]["table1"]
        for row in ROWS:
            ours = " | ".join(measured_cell(table, row, c) for c in COLUMNS)
            paper = " / ".join(f"{c:.1f}" for c in PAPER_TABLE1[task][group][row])
            lines.append(f"| {task} (`{family}`) | {row} | {ours} | {group}: {paper} |")
    note = f"\n\nNot run yet: {', '.join(missing)}." if missing else ""
    return f"""## The three tasks side by side: Table 1 at CPU scale beside the paper's

Each measured row is the task's own section above
(`experiments/table1/table1.py --config configs/<task>_cpu_table1.yaml`),
success % [95% Wilson interval]; the paper's row is its Table 1 for the same task, for our family's
group where the paper has it (BC here for Lift; ACT, which the paper does not run in simulation, is
shown beside BC). The paper's numbers come from robomimic's human datasets on a GPU, ours from scripted
demonstrations on 2 CPU cores: compare the ordering of the columns within a task, not the values.

{chr(10).join(lines)}{note}

Reproduce: `.venv/bin/python experiments/table1/table1.py --summary`.
"""


def summary() -> None:
    stored = {}
    for task, short in SHORT.items():
        path = RESULTS / f"{short}_table1.json"
        if path.exists():
            stored[task] = json.loads(path.read_text())
    markdown = summary_markdown(stored)
    update_section("tasks_table1", markdown)
    print(markdown)


def main() -> None:
    parser = run_parser(__doc__.splitlines()[0], "configs/lift_cpu_table1.yaml", out=None)
    parser.add_argument("--summary", action="store_true", help="only the three tasks side by side, from stored results")
    args = parser.parse_args()
    if args.summary:
        summary()
    else:
        run_table(parser, args)


if __name__ == "__main__":
    main()
