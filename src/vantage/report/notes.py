"""What a report cannot show yet: one sentence per missing part of the results (a run in progress,
a strategy without a surrogate, a final evaluation not done), so a report can be written at any time."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import vantage.report.figures as figures
from vantage.optim.strategies import known_strategy, strategy_class, table_strategies
from vantage.pipeline.run_results import RunResults, StrategyResult, ViewCount
from vantage.report.tables import format_views

BASE_LABEL = "base π0"


def _table_needs(key: str) -> tuple[str, ...]:
    """The strategies whose presence makes a table expected: any of Table 1's; of Table 2's, one that
    fine-tunes on several views (grouped, a set or a plan)."""
    names = table_strategies(key)
    if key == "table1":
        return names
    return tuple(n for n in names if strategy_class(n).trains_on_several())


def _has_surrogate(strat: StrategyResult) -> bool:
    cls = known_strategy(strat.strategy)
    return cls is not None and cls.surrogate


def table_absence(results: RunResults, key: str) -> str:
    """Why a table is missing: the run has none of its strategies, or it is not finished yet."""
    label = "Table 1" if key == "table1" else "Table 2"
    kinds = {s.strategy for s in results.strategies}
    if results.strategies and not kinds & set(_table_needs(key)):
        wanted = " / ".join(_table_needs(key))
        return f"{label} needs a {wanted} strategy in the run (add one to `compare`)."
    return f"{label} is not in the results yet (it is built once the final evaluations are done)."


def missing_parts(results: RunResults | Mapping[str, Any]) -> list[str]:
    """One sentence per part of a full report that these results do not (yet) have."""
    results = RunResults.of(results)
    notes: list[str] = []
    if results.wall_seconds is None:
        notes.append("Wall time is not recorded: the run may still be in progress.")
    if not results.base.final:
        notes.append(f"The {BASE_LABEL} policy has no final evaluation yet.")
    for strat in results.strategies:
        notes += _strategy_gaps(strat)
    for key in ("table1", "table2"):
        if not results.tables.get(key):
            notes.append(table_absence(results, key))
    if not results.strategies:
        notes.append("The results hold no strategies: no trials, progression or convergence to show.")
    elif not any(_has_surrogate(s) or usable_snapshots(s) for s in results.strategies):
        notes.append("No GP snapshots: no strategy of this run fits a GP, so there are no GP-round figures.")
    if not success_panels(results):
        notes.append("No per-view final results: the success map over Θ is omitted.")
    if not results.config:
        notes.append("The run config is not recorded.")
    return notes


def _strategy_gaps(strat: StrategyResult) -> list[str]:
    name, trials = strat.name, strat.trials
    notes = []
    if not trials:
        notes.append(f"Strategy {name} has no trials yet.")
    for state, what in (("pending", "still pending"), ("failed", "failed")):
        count = sum(1 for t in trials if t.state == state)
        if count:
            notes.append(f"Strategy {name}: {count} trial{'s' * (count != 1)} {what}.")
    if trials and not strat.best:
        notes.append(f"Strategy {name} has no best trial yet.")
    if not strat.final:
        notes.append(f"Strategy {name} has no final evaluation of its best trial yet.")
    if _has_surrogate(strat) and not usable_snapshots(strat):
        notes.append(f"Strategy {name} has no usable GP snapshots yet.")
    return notes


def usable_snapshots(strat: StrategyResult) -> list[dict[str, Any]]:
    """The strategy's GP snapshots that hold a drawable posterior."""
    return [s for s in strat.snapshots if figures.snapshot_arrays(s) is not None]


def panel_label(strat: StrategyResult) -> str:
    """A selection's success-map panel title: its name and the view(s) its fine-tune trained on."""
    views = strat.best.views if strat.best else []
    where = f"best view {format_views(views)}" if len(views) == 1 else f"{len(views)} views" if views else "best"
    return f"{strat.name}, {where}"


def success_panels(results: RunResults, only: Sequence[StrategyResult] | None = None) -> dict[str, list[ViewCount]]:
    """Panel label → per-view counts: base π0 first, then each strategy's selected policy (or those of ``only``)."""
    panels: dict[str, list[ViewCount]] = {}
    if results.base.final and results.base.final.per_view:
        panels[BASE_LABEL] = results.base.final.per_view
    for strat in results.strategies if only is None else only:
        if not strat.final or not strat.final.per_view:
            continue
        label = panel_label(strat)
        while label in panels:
            label += "'"
        panels[label] = strat.final.per_view
    return panels
