"""Numbers as people read them: table cells with their interval, views, durations.

A table cell is the mean success over cameras with the 95% interval of its scene design (see
:mod:`vantage.intervals`); it prints in percent with one decimal, "25.0 [15.2, 38.2]".
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from vantage.pipeline.run_results import Cell, Difference, RunResults, SeedSummary, StrategyBudget


def _as_cell(cell: Cell | Mapping[str, Any] | None) -> Cell | None:
    return cell if cell is None or isinstance(cell, Cell) else Cell.model_validate(dict(cell))


def cell_mean(cell: Cell | Mapping[str, Any] | None) -> float | None:
    """A cell's mean success in [0, 1] (``mean``, else successes/trials); None when missing."""
    cell = _as_cell(cell)
    return cell.rate() if cell else None


def format_cell(cell: Cell | Mapping[str, Any] | None) -> str:
    """A table cell in percent with one decimal: "mean [low, high]" (the 95% interval), e.g. "25.0 [15.2, 38.2]".

    Results written before the Wilson interval carry a half-width ``ci95`` instead: "58.0 ± 13.7".
    "—" when missing.
    """
    cell = _as_cell(cell)
    mean = cell.rate() if cell else None
    if mean is None:
        return "—"
    if interval := cell.interval():
        return f"{100 * mean:.1f} [{100 * interval[0]:.1f}, {100 * interval[1]:.1f}]"
    if cell.ci95 is None or not math.isfinite(cell.ci95):
        return f"{100 * mean:.1f}"
    return f"{100 * mean:.1f} ± {100 * cell.ci95:.1f}"


def best_columns(row: Sequence[Cell | None]) -> set[int]:
    """Columns holding the highest mean of a row (as printed), when the row has at least two numbers."""
    means = {i: round(100 * m, 1) for i, c in enumerate(row) if (m := cell_mean(c)) is not None}
    if len(means) < 2:
        return set()
    top = max(means.values())
    return {i for i, m in means.items() if m == top}


def format_views(views: Sequence[Sequence[float]] | None) -> str:
    """Views as "(30, 15)" or "(30, 15), (−45, 0.5)": at most one decimal, enough for a camera mount."""
    return ", ".join(f"({_degrees(h)}, {_degrees(v)})" for h, v in views or []) or "—"


def _degrees(value: float) -> str:
    return f"{round(float(value), 1):g}"


def format_duration(seconds: float | None) -> str:
    """A wall time as "12.3 s", "4 min 05 s" or "2 h 03 min"; "not recorded" when None."""
    if seconds is None or not math.isfinite(float(seconds)):
        return "not recorded"
    seconds = float(seconds)
    if seconds < 60:
        return f"{seconds:.1f} s"
    if seconds < 3600:
        return f"{int(seconds // 60)} min {int(seconds % 60):02d} s"
    return f"{int(seconds // 3600)} h {int(seconds % 3600 // 60):02d} min"


def finetune_count(budget: StrategyBudget) -> str:
    """A strategy's fine-tunes, with how many of them a recorded landscape answered."""
    return f"{budget.finetunes} ({budget.recorded} recorded)" if budget.recorded else str(budget.finetunes)


def format_difference(diff: Difference | None) -> str:
    """A paired difference in points with its 95% interval: "+12.5 [+3.1, +21.9]"; "—" when missing."""
    if diff is None or diff.mean is None or diff.low is None or diff.high is None:
        return "—"
    return f"{100 * diff.mean:+.1f} [{100 * diff.low:+.1f}, {100 * diff.high:+.1f}]"


def scene_wording(scenes: str | None) -> str:
    """How a run's initial scenes were drawn, in words (results before scene designs: shared)."""
    if scenes == "per_view":
        return "a scene of its own per view and rollout (independent rollouts), the same for every policy"
    return ("shared: rollout i starts from the same scene at every view, the same for every policy "
            "(its rollouts are as many independent draws as rollouts per view)")  # fmt: skip


def interval_wording(results: RunResults) -> str:
    """Which interval the run's cells carry."""
    if results.evaluation.scenes == "per_view":
        return "Wilson, independent rollouts"
    if results.evaluation.scenes == "shared":
        return "Student's t over scene means, shared scenes"
    return "Wilson; scenes shared across views (recorded before per-view scenes)"


def seed_caption(summary: SeedSummary) -> str:
    """What the across-seeds table shows, in one sentence."""
    return (f"Success over Θ (%) per training and strategy seed; the mean with Student's t interval over seeds; "
            f"the difference from {summary.reference} on the same scenes, over seeds.")  # fmt: skip


def seed_table(summary: SeedSummary) -> tuple[list[str], list[list[str]]]:
    """The across-seeds table: success over Θ (%) per seed, the mean over seeds [95% t interval], and the
    difference from the reference entry (points) [95% t interval over seeds] with its p-value."""
    header = ["entry", *[f"seed {s}" for s in summary.seeds], "mean over seeds",
              f"− {summary.reference} (points), p"]  # fmt: skip
    rows = []
    for col in summary.columns:
        per_seed = ["—" if r is None else f"{100 * r:.1f}" for r in col.per_seed]
        mean = col.over_seeds
        over = (
            "—"
            if mean is None or mean.mean is None
            else f"{100 * mean.mean:.1f} [{100 * mean.low:.1f}, {100 * mean.high:.1f}]"
        )
        diff = col.vs_reference
        p = f", p = {diff.p_value:.2g}" if diff is not None and diff.p_value is not None else ""
        versus = "reference" if col.column == summary.reference else format_difference(diff) + p
        rows.append([col.column, *per_seed, over, versus])
    return header, rows
