"""What a report cannot show yet: one sentence per missing part of the results (a run in progress,
a strategy without a surrogate, a final evaluation not done), so a report can be written at any time."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from vantage.optim.strategies import known_strategy, strategy_class, table_strategies
from vantage.report import figures
from vantage.report.tables import format_views

Record = Mapping[str, Any]
BASE_LABEL = "base π0"


def _table_needs(key: str) -> tuple[str, ...]:
    """The strategies whose presence makes a table expected: any of Table 1's, a grouped one of Table 2's."""
    names = table_strategies(key)
    return names if key == "table1" else tuple(n for n in names if strategy_class(n).grouped)


def _has_surrogate(strat: Record) -> bool:
    cls = known_strategy(strat.get("strategy"))
    return cls is not None and cls.surrogate


def table_absence(results: Record, key: str) -> str:
    """Why a table is missing: the run has none of its strategies, or it is not finished yet."""
    label = "Table 1" if key == "table1" else "Table 2"
    kinds = {s.get("strategy") for s in results.get("strategies") or []}
    if results.get("strategies") and not kinds & set(_table_needs(key)):
        wanted = " / ".join(_table_needs(key))
        return f"{label} needs a {wanted} strategy in the run (add one to `compare`)."
    return f"{label} is not in the results yet (it is built once the final evaluations are done)."


def missing_parts(results: Record) -> list[str]:
    """One sentence per part of a full report that these results do not (yet) have."""
    notes: list[str] = []
    if results.get("wall_seconds") is None:
        notes.append("Wall time is not recorded: the run may still be in progress.")
    if not (results.get("base") or {}).get("final"):
        notes.append(f"The {BASE_LABEL} policy has no final evaluation yet.")
    for strat in results.get("strategies") or []:
        notes += _strategy_gaps(strat)
    tables = results.get("tables") or {}
    for key in ("table1", "table2"):
        if not tables.get(key):
            notes.append(table_absence(results, key))
    if not results.get("strategies"):
        notes.append("The results hold no strategies: no trials, progression or convergence to show.")
    elif not any(_has_surrogate(s) or usable_snapshots(s) for s in results["strategies"]):
        notes.append("No GP snapshots: no strategy of this run fits a GP, so there are no GP-round figures.")
    if not success_panels(results):
        notes.append("No per-view final results: the success map over Θ is omitted.")
    if not results.get("config"):
        notes.append("The run config is not recorded.")
    return notes


def _strategy_gaps(strat: Record) -> list[str]:
    name = strat.get("name", "?")
    trials = strat.get("trials") or []
    notes = []
    if not trials:
        notes.append(f"Strategy {name} has no trials yet.")
    for state, what in (("pending", "still pending"), ("failed", "failed")):
        count = sum(1 for t in trials if t.get("state") == state)
        if count:
            notes.append(f"Strategy {name}: {count} trial{'s' * (count != 1)} {what}.")
    if trials and not strat.get("best"):
        notes.append(f"Strategy {name} has no best trial yet.")
    if not strat.get("final"):
        notes.append(f"Strategy {name} has no final evaluation of its best trial yet.")
    if _has_surrogate(strat) and not usable_snapshots(strat):
        notes.append(f"Strategy {name} has no usable GP snapshots yet.")
    return notes


def usable_snapshots(strat: Record) -> list[Record]:
    return [s for s in strat.get("snapshots") or [] if figures.snapshot_arrays(s) is not None]


def success_panels(results: Record) -> dict[str, list[Record]]:
    """Panel label → per-view list: base π0 first, then each strategy's selected policy."""
    panels: dict[str, list[Record]] = {}
    base = (results.get("base") or {}).get("final") or {}
    if base.get("per_view"):
        panels[BASE_LABEL] = base["per_view"]
    for strat in results.get("strategies") or []:
        final = strat.get("final") or {}
        if not final.get("per_view"):
            continue
        views = figures.trial_views(strat.get("best") or {})
        where = f"best view {format_views(views)}" if len(views) == 1 else f"{len(views)} views" if views else "best"
        label = f"{strat.get('name', '?')}, {where}"
        while label in panels:
            label += "'"
        panels[label] = final["per_view"]
    return panels
