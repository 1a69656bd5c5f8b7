"""The numbers of a run's results: table cells with their intervals, final summaries, Tables 1 and 2.

A table cell is the mean over cameras of each camera's success rate, p̂ = (1/K) Σ_k s_k/n_k, with
its 95% Wilson score interval for n = Σ_k n_k trials (Wilson, 1927; Brown, Cai & DasGupta, 2001).
With equal rollouts per camera, p̂ is the pooled rate, and the pooled binomial variance p(1−p)/n
bounds the variance of the mean over these cameras, Σ_k p_k(1−p_k)/(K² n_k), from above, so the
interval is conservative. Unlike the normal-approximation half-width it does not collapse to zero
at 0% or 100%: 2/2 successes give [34%, 100%], not "100 ± 0".
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from vantage.optim.strategies import known_strategy, table_strategies
from vantage.pipeline.run_results import Cell, FinalSummary, ResultTable, StrategyResult, Tables, TrialResult

TABLE_ROWS = ("default view", "over Θ", "dynamic")


#: The two-sided 95% normal quantile.
Z95 = 1.959963984540054


def wilson_interval(rate: float, trials: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a binomial rate observed over ``trials``.

    (p̂ + z²/2n ± z·√(p̂(1−p̂)/n + z²/4n²)) / (1 + z²/n).
    """
    if trials < 1:
        raise ValueError(f"trials must be at least 1, got {trials}")
    z2n = z * z / trials
    centre = (rate + z2n / 2) / (1 + z2n)
    half = z * math.sqrt(rate * (1 - rate) / trials + z2n / (4 * trials)) / (1 + z2n)
    low = 0.0 if rate <= 0 else max(0.0, centre - half)  # exact at the edges (no rounding residue)
    high = 1.0 if rate >= 1 else min(1.0, centre + half)
    return low, high


def cell(records: Sequence[dict[str, Any]]) -> Cell | None:
    """Mean success over cameras, with its 95% Wilson interval (``low``, ``high``); None without records."""
    if not records:
        return None
    rates = [r["successes"] / r["trials"] for r in records]
    trials = int(sum(r["trials"] for r in records))
    mean = float(sum(rates) / len(rates))
    low, high = wilson_interval(mean, trials)
    return Cell(successes=int(sum(r["successes"] for r in records)), trials=trials, mean=mean, low=low, high=high)


def final_summary(
    default: dict[str, Any], views: Sequence[dict[str, Any]], paths: Sequence[dict[str, Any]]
) -> FinalSummary:
    """A policy's final evaluation from per-camera evaluation records (default view, final views, moving paths)."""
    return FinalSummary(
        default=cell([default]),
        views=cell(views),
        dynamic=cell(paths),
        per_view=[{"view": r["view"], "successes": r["successes"], "trials": r["trials"]} for r in views],
        per_path=[{"path": r["camera"], "successes": r["successes"], "trials": r["trials"]} for r in paths],
    )


def _final_cells(final: FinalSummary | None) -> list[Cell | None]:
    if final is None:
        return [None] * len(TABLE_ROWS)
    return [final.default, final.views, final.dynamic]


def _table(title: str, columns: list[tuple[str, FinalSummary | None]]) -> ResultTable:
    cols = [_final_cells(final) for _, final in columns]
    return ResultTable(
        title=title,
        columns=[label for label, _ in columns],
        rows=list(TABLE_ROWS),
        cells=[[col[r] for col in cols] for r in range(len(TABLE_ROWS))],
    )


def _column(strategy: StrategyResult) -> str:
    """A strategy's Table 1 header: its class's ``column`` when the entry keeps the strategy's name."""
    cls = known_strategy(strategy.strategy)
    return cls.column_label() if cls is not None and strategy.name == cls.name else strategy.name


def _columns(
    table: str, strategies: Sequence[StrategyResult], label=lambda s: s.name
) -> list[tuple[str, FinalSummary | None]]:
    return [(label(s), s.final) for kind in table_strategies(table) for s in strategies if s.strategy == kind]


def tables(base_final: FinalSummary | None, strategies: Sequence[StrategyResult]) -> Tables:
    """Table 1 (base, grid, standard, vantage) and Table 2 (VR entries against vantage), as present.

    Which strategies each table compares, and in what order, is their registered classes' facts.
    """
    t1 = [("base", base_final), *_columns("table1", strategies, _column)]
    t2 = _columns("table2", strategies)
    # Table 2 compares fine-tunes on several views: viewpoint randomization, grid-K, a chosen set
    grouped = any((cls := known_strategy(s.strategy)) is not None and (cls.grouped or cls.builds_set)
                  for s in strategies)  # fmt: skip
    return Tables(
        table1=_table("Success rates: base policy, grid, standard (random) and Vantage views", t1)
        if len(t1) > 1
        else None,
        table2=_table("Viewpoint randomization against Vantage", [("base", base_final), *t2]) if grouped else None,
    )


def trial_record(trials: Sequence[Any], policies: dict[int, str]) -> list[TrialResult]:
    """One trial result per fine-tune: a VR group's suggestions become one trial with several views, and
    a set strategy's trial lists the set it extends before its own view."""
    groups: dict[int, list[Any]] = {}
    for t in trials:
        groups.setdefault(t.group, []).append(t)
    out = []
    for members in groups.values():
        head = members[0]
        out.append(
            TrialResult(
                id=head.id,
                round=head.round,
                views=[v.as_list() for v in head.context] + [m.view.as_list() for m in members],
                context=len(head.context),
                state=head.state,
                successes=head.successes,
                trials=head.trials,
                rate=head.success_rate,
                policy=policies.get(head.group),
            )
        )
    return out
