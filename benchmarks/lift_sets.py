"""K views for one fine-tune on Lift at CPU scale: set strategies against VR-K and grid-K (Table 2 rows).

Runs (or resumes) ``vantage run configs/lift_cpu_sets.yaml`` in the Lift table's run folder
(``runs/lift_cpu_table1``), where the table run and ``lift_landscape.py`` have fine-tuned π0 on every
candidate mount already: the set strategies' single-view searches are found by key, and what is new is
each set's fine-tune and the final evaluations on held-out scenes. Writes Table 2 with each strategy's
budget (fine-tunes, views and demonstrations recorded, CPU minutes) into BENCHMARKS.md and the results
into benchmarks/results/lift_sets.json.

    .venv/bin/python benchmarks/lift_sets.py [--config configs/lift_cpu_sets.yaml] [--out runs/lift_cpu_table1]
        [--only vr2,grid2,...]   # some strategies first; a later run without --only adds the rest by key
"""

from __future__ import annotations

from _report import RESULTS, ROOT, machine, reproduce_command, update_section
from table1 import compute_minutes, held_out, resume_run, run_parser, wall_note
from vantage.fileio import write_json
from vantage.pipeline.config import load_config
from vantage.report import tables_markdown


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
{ev.final_rollouts} rollouts. Run {results.created} → {results.finished}; {wall_note(results)}.
Work logged in the run folder, which the table run and the landscape share, summed over processes:
{", ".join(f"{k} {v:.0f} min" for k, v in minutes.items())}; each strategy's own cost is its budget row
below (a fine-tune two strategies share is counted in full for both).{still}

{tables_markdown(results)}

Selected views: {selected}.
"""
    update_section("lift_sets", markdown)
    print(markdown)


if __name__ == "__main__":
    main()
