"""The results of a finished ``vantage run``: each strategy's trials, selection, final evaluation and
budget, the tables, and the work the run folder's log holds (:class:`~vantage.pipeline.run_results.RunResults`)."""

from __future__ import annotations

from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from vantage.pipeline import results as res
from vantage.pipeline.artifacts import RunDir
from vantage.pipeline.config import RunConfig
from vantage.pipeline.final import Choice
from vantage.pipeline.jobs import finetune_dir, rendered_path
from vantage.pipeline.plan_columns import plan_results
from vantage.pipeline.rounds import entries_by_name, finetune_views, groups_of
from vantage.pipeline.run_results import (
    BaseResult,
    EvaluationSummary,
    FinalSummary,
    RunResults,
    StrategyBudget,
    StrategyResult,
    WorkCount,
)
from vantage.study import Study, Trial
from vantage.viewpoints import DEFAULT_VIEW, REFERENCE_PATHS


def utc_now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def assemble_results(
    cfg: RunConfig,
    run: RunDir,
    studies: dict[str, Study],
    choices: dict[str, Choice | None],
    base: str,
    finals: dict[str, FinalSummary | None],
    started_at: str,
    plans: dict[str, str] | None = None,
) -> RunResults:
    strategies = []
    work = list(run.work())
    d0_demos = demo_count(rendered_path(run, cfg, DEFAULT_VIEW))  # read once for every strategy's budget
    for name, entry in entries_by_name(cfg).items():
        study = studies[name]
        trials = study.trials()
        groups = groups_of(trials)
        entry_cfg = cfg.for_entry(entry)
        policies = {g: run.relative(finetune_dir(run, entry_cfg, list(finetune_views(ms)))) for g, ms in groups.items()}
        records = res.trial_record(trials, policies)
        chosen = choices[name]
        best_id = groups[chosen[0].group][0].id if chosen else None  # a group's record has its first trial's id
        strategies.append(
            StrategyResult(
                name=name,
                strategy=entry.strategy,
                store=run.relative(study.path),
                trials=records,
                best=next((r for r in records if r.id == best_id), None),
                selection=chosen[2] if chosen else None,
                estimate=chosen[1] if chosen else None,
                final=finals.get(name),
                snapshots=study.snapshots(),
                budget=strategy_budget(entry_cfg, run, groups, work, d0_demos),
                column=entry.column,
                seed=entry.seed,
            )
        )
    plan_columns = plan_results(cfg, run, plans or {}, finals)
    ev = cfg.evaluation
    return RunResults(
        name=cfg.name,
        task=cfg.task,
        created=started_at,
        finished=utc_now(),
        config=cfg.model_dump(mode="json"),
        evaluation=EvaluationSummary(
            views=[v.as_list() for v in ev.objective_views()],
            rollouts=ev.rollouts,
            final_views=[v.as_list() for v in ev.final_view_list()],
            final_rollouts=ev.final_rollout_count(),
            final_default_rollouts=ev.final_default_rollout_count(),
            paths=[p.label() for p in REFERENCE_PATHS] if ev.dynamic else [],
            seed=ev.seed,
            final_seed=ev.final_scene_seed(),
            scenes=ev.scenes,
        ),
        base=BaseResult(policy=run.relative(base), final=finals.get("base")),
        strategies=strategies,
        plans=plan_columns,
        tables=res.tables(finals.get("base"), strategies),
        seeds=res.seed_summary([*strategies, *plan_columns], cfg.reference_column(), cfg.seeds) if cfg.seeds else None,
        work=work_summary(run),
    )


def strategy_budget(
    cfg: RunConfig, run: RunDir, groups: dict[int, list[Trial]], work: list[dict[str, Any]], d0_demos: int | None
) -> StrategyBudget:
    """A strategy's cost: its fine-tunes, the distinct views they trained on (each a recording session on a
    rig) with their demonstrations, and the CPU minutes the work log holds for the jobs of the fine-tunes
    made here: their renders, training and evaluations. A recorded fine-tune (its counts read from
    ``study.recorded``, no folder here) adds no minutes, even where another column rendered its view."""
    dirs = {finetune_dir(run, cfg, list(finetune_views(ms))): finetune_views(ms) for ms in groups.values()}
    made = {folder: vs for folder, vs in dirs.items() if folder.exists()}  # renamed into place whole
    made_names = {folder.name for folder in made}
    views = {v for vs in dirs.values() for v in vs}
    per_view = cfg.demos.per_view or d0_demos
    renders = {rendered_path(run, cfg, v, cfg.demos.per_view).name for vs in made.values() for v in vs}
    seconds = [
        line["seconds"]
        for line in work
        if (line["kind"] == "finetune" and f"ft-{line['key']}" in made_names)
        or (line["kind"] == "evaluate" and line.get("policy") in made_names)
        or (line["kind"] == "render" and line["key"].rsplit("/", 1)[-1] in renders)
    ]
    return StrategyBudget(
        finetunes=len(groups),
        views=len(views),
        demos=None if per_view is None else per_view * len(views),
        cpu_minutes=round(sum(seconds) / 60, 1) if seconds else None,
        recorded=len(dirs) - len(made),
    )


def demo_count(path: Path) -> int | None:
    from vantage.data.hdf5 import demo_names, open_dataset

    if not path.is_file():
        return None
    with open_dataset(path) as f:
        return len(demo_names(f))


def work_summary(run: RunDir) -> dict[str, WorkCount]:
    """Jobs actually done (not reused) by kind, with their summed seconds."""
    out: dict[str, WorkCount] = {}
    for line in run.work():
        entry = out.setdefault(line["kind"], WorkCount())
        entry.count += 1
        entry.seconds = round(entry.seconds + line["seconds"], 1)
    return out
