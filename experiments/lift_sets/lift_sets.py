"""K views for one fine-tune on Lift at CPU scale: set strategies against VR-K and grid-K (Table 2 rows).

Runs (or resumes) ``vantage run configs/lift_cpu_sets.yaml`` in the Lift table's run folder
(``runs/lift_cpu_table1``), where the table run and ``vantage landscape record`` have fine-tuned π0 on every
candidate mount already: the set strategies' single-view searches are found by key, and what is new is
each set's fine-tune and the final evaluations on held-out scenes. Writes Table 2 with each strategy's
budget (fine-tunes, views and demonstrations recorded, CPU minutes) into docs/benchmarks/tasks.md and the results
into benchmarks/results/lift_sets.json.

    .venv/bin/python experiments/lift_sets/lift_sets.py [--config configs/lift_cpu_sets.yaml] \\
        [--out runs/lift_cpu_table1]
        [--only vr2,grid2,...]   # some strategies first; a later run without --only adds the rest by key
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))  # _report.py
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "table1"))
from _report import RESULTS, ROOT, machine, reproduce_command, update_section
from table1 import compute_minutes, held_out, resume_run, run_parser, wall_note
from vantage.fileio import write_json
from vantage.pipeline.config import load_config
from vantage.report import tables_markdown
from vantage.report.tables import format_cell

#: the Lift table's columns that share this run's π0, fine-tune and held-out scenes: K = 1 and K = 8
TABLE1_REFERENCES = {"vantage": 1, "vr1": 1, "vr8": 8}
FIGURE = ROOT / "docs" / "lift_cpu" / "k_views.png"


def over_theta(tables: dict) -> dict[str, dict]:
    """Each column's "over Θ" cell of a results file's tables (table2 over table1 where both have it)."""
    cells: dict[str, dict] = {}
    for key in ("table1", "table2"):
        table = tables.get(key)
        if table and "over Θ" in table["rows"]:
            row = table["cells"][table["rows"].index("over Θ")]
            cells.update(dict(zip(table["columns"], row, strict=True)))
    return cells


def k_of(name: str, entries: dict) -> int | None:
    """K of a compared column: its set size or its views per fine-tune."""
    entry = entries.get(name)
    if entry is None:
        return None
    return entry.set_size or entry.vr_views


def k_figure(points: list[tuple[str, int, dict]], base: dict | None, path=FIGURE) -> None:
    """Success over Θ (95% interval) against K, one marker per strategy family."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    styles = {"vr": ("o", "tab:gray"), "grid": ("s", "tab:blue"), "cover": ("D", "tab:red"),
              "vantage": ("D", "tab:red"), "vset": ("^", "tab:orange")}  # fmt: skip
    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    if base is not None:
        ax.axhline(100 * base["mean"], color="k", lw=0.8, ls=":", label=f"π0 {100 * base['mean']:.1f}%")
    for i, (name, k, cell) in enumerate(points):
        family = next((f for f in styles if name.startswith(f)), "vr")
        marker, color = styles[family]
        x = k * (1 + 0.04 * (i % 3 - 1))  # a little apart where several share a K
        mean, low, high = (100 * cell[key] for key in ("mean", "low", "high"))
        ax.errorbar([x], [mean], yerr=[[mean - low], [high - mean]], fmt=marker, color=color, capsize=3)
        ax.annotate(name, (x, mean), textcoords="offset points", xytext=(5, 3), fontsize=7)
    ax.set_xscale("log", base=2)
    ks = sorted({k for _, k, _ in points})
    ax.set_xticks(ks, [str(k) for k in ks])
    ax.set_ylim(0, 100)
    ax.set_xlabel("K: views whose demonstrations one fine-tune adds to D0")
    ax.set_ylabel("success over Θ, held-out scenes (%)")
    ax.legend(loc="upper left", fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main() -> None:
    parser = run_parser(__doc__.splitlines()[0], "configs/lift_cpu_sets.yaml")
    args = parser.parse_args()
    cfg, _, results, wall_min = resume_run(args)
    minutes = compute_minutes(results)
    write_json(
        RESULTS / "lift_sets.json",
        {
            "config": args.config,
            "tables": results.tables.as_json(),
            "selected": {s.name: s.best.as_json() if s.best else None for s in results.strategies},
            "budgets": {s.name: s.budget.as_json() if s.budget else None for s in results.strategies},
            "last_sitting_wall_min": round(wall_min, 1),
            "compute_min_by_kind": minutes,
            "machine": machine(),
        },
    )
    selected = "; ".join(f"{s.name}: {[list(v) for v in s.best.views]}" for s in results.strategies if s.best)
    ev = results.evaluation
    ran = {s.name for s in results.strategies}
    left = [e.name for e in load_config(ROOT / args.config).entries() if e.name not in ran]
    still = f" Still to run from the config (`--only` left them out): {', '.join(left)}." if left else ""
    per_view = f"its first {cfg.demos.per_view}" if cfg.demos.per_view else f"all {cfg.demos.episodes}"
    own = [f"{e.name} {e.demos_per_view}" for e in cfg.entries() if e.demos_per_view]
    per_column = f" except at equal total demonstrations (demos per view: {', '.join(own)})" if own else ""
    markdown = f"""## Lift at CPU scale: K views for one fine-tune (set strategies, VR-K, grid-K)

`{reproduce_command("lift_sets.py", parser, args)}` = `vantage run {args.config} --out {args.out} --resume`:
the Lift table's π0, demonstrations, {len(cfg.study.optimizer.get("candidates") or [])} candidate mounts and
objective ({len(ev.views)} views × {ev.rollouts} rollouts, scene seed {ev.seed}); every view's data is
{per_view} demonstrations (equal views, equal demonstrations per view){per_column}. π0 and each strategy's final
K-view fine-tune re-evaluated on {held_out(ev)}: "over Θ" = {len(ev.final_views)} views ×
{ev.final_rollouts} rollouts. {wall_note(results)}.
Work logged in the run folder, which the table run and the landscape share, summed over processes:
{", ".join(f"{k} {v:.0f} min" for k, v in minutes.items())}; each strategy's own cost is its budget row
below (a fine-tune two strategies share is counted in full for both).{still}

{tables_markdown(results)}

Selected views: {selected}.
"""
    markdown += k_section(cfg, results)
    update_section("lift_sets", markdown)
    print(markdown)


def k_section(cfg, results) -> str:
    """The K = 1 and K = 8 columns of the Lift table beside this run's, and the figure of all of them."""
    table1 = json.loads((RESULTS / "lift_table1.json").read_text())
    ours, theirs = over_theta(results.tables.as_json()), over_theta(table1["tables"])
    entries = {e.name: e for e in cfg.entries()}
    points = [(name, k, ours[name]) for name in ours if (k := k_of(name, entries)) is not None]
    points += [(f"{name} (table)", k, theirs[name]) for name, k in TABLE1_REFERENCES.items() if name in theirs]
    points.sort(key=lambda p: p[1])
    k_figure(points, ours.get("base"))
    same_base = ours.get("base") and theirs.get("base") and ours["base"]["successes"] == theirs["base"]["successes"]
    base_note = ("π0's final evaluation here repeats the table's exactly" if same_base
                 else "π0's final evaluation here differs from the table's: compare within each run")  # fmt: skip
    rows = "\n".join(f"| {name} | {k} | {format_cell(cell)} |" for name, k, cell in points)
    return f"""
Over Θ by K, with the Lift table's one-view and eight-view columns (`benchmarks/results/lift_table1.json`:
the same π0, fine-tune settings and held-out scenes; "vantage (table)" is that table's Vantage selection,
one view, and VR-1 and VR-8 one fine-tune on 1 and 8 random mounts). {base_note}.

| column | K | over Θ, % [95% interval] |
|---|---:|---|
{rows}

![success over Θ against K](docs/lift_cpu/k_views.png)
"""


if __name__ == "__main__":
    main()
