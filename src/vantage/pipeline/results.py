"""The numbers of a run's results: table cells with their intervals, final summaries, Tables 1 and 2.

A table cell is the mean over cameras of each camera's success rate, p̂ = (1/K) Σ_k s_k/n_k, with the
95% interval that fits how its rollouts' scenes were drawn (:mod:`vantage.intervals`): Wilson's on the
pooled count under per-view scenes (independent rollouts), Student's t over the scene means under
shared ones. Each selection's final evaluation also carries its paired difference against π0, row by
row, on the same cameras, rollouts and scenes.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from vantage.intervals import (
    Interval,
    SceneDesign,
    outcomes_of,
    over_repeats,
    over_views,
    paired_difference,
    wilson_interval,
)
from vantage.optim.strategies import known_strategy, table_strategies
from vantage.pipeline.run_results import (
    Cell,
    Difference,
    FinalSummary,
    PairedDifferences,
    PlanResult,
    ResultTable,
    SeedColumn,
    SeedSummary,
    StrategyResult,
    Tables,
    TrialResult,
)

TABLE_ROWS = ("default view", "over Θ", "dynamic")


def cell(records: Sequence[dict[str, Any]], scenes: SceneDesign = "per_view") -> Cell | None:
    """Mean success over cameras with the 95% interval of ``scenes``; None without records.

    Shared scenes need each record's per-rollout outcomes (``rollouts``); records without them (counts
    told by hand, a recorded landscape) get the Wilson interval, named as such.
    """
    if not records:
        return None
    rates = [r["successes"] / r["trials"] for r in records]
    trials = int(sum(r["trials"] for r in records))
    successes = int(sum(r["successes"] for r in records))
    mean = float(sum(rates) / len(rates))
    if scenes == "shared" and all(r.get("rollouts") for r in records):
        iv = over_views(outcomes_of(_labelled(records)), "shared")
        return Cell(successes=successes, trials=trials, mean=mean, low=iv.low, high=iv.high, stderr=iv.stderr,
                    method=iv.method)  # fmt: skip
    low, high = wilson_interval(mean, trials)
    stderr = (mean * (1 - mean) / trials) ** 0.5  # the pooled binomial one (vantage.intervals)
    return Cell(successes=successes, trials=trials, mean=mean, low=low, high=high, stderr=stderr, method="wilson")


def _labelled(records: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Records with a distinct camera label each (a record's ``camera``, else its position)."""
    return [{**r, "camera": r.get("camera", i)} for i, r in enumerate(records)]


def _as_difference(iv: Interval) -> Difference:
    return Difference(mean=iv.mean, low=iv.low, high=iv.high, stderr=iv.stderr, clusters=iv.clusters,
                      method=iv.method, p_value=iv.p_value)  # fmt: skip


def difference(
    records: Sequence[dict[str, Any]], reference: Sequence[dict[str, Any]], scenes: SceneDesign
) -> Difference | None:
    """The paired difference of two policies' records on the same cameras (None without per-rollout outcomes)."""
    if not records or not reference or not all(r.get("rollouts") for r in [*records, *reference]):
        return None
    iv = paired_difference(outcomes_of(_labelled(records)), outcomes_of(_labelled(reference)), scenes)
    return _as_difference(iv)


FinalRecords = tuple[dict[str, Any], Sequence[dict[str, Any]], Sequence[dict[str, Any]]]  # default, views, paths


def paired_differences(
    records: FinalRecords, base: FinalRecords, scenes: SceneDesign = "per_view"
) -> PairedDifferences:
    """One policy's final records minus another's, row by row (default view, final views, moving paths), paired
    on the same cameras, rollouts and scenes."""
    return PairedDifferences(
        default=difference([records[0]], [base[0]], scenes),
        views=difference(records[1], base[1], scenes),
        dynamic=difference(records[2], base[2], scenes),
    )


def final_summary(
    default: dict[str, Any],
    views: Sequence[dict[str, Any]],
    paths: Sequence[dict[str, Any]],
    scenes: SceneDesign = "per_view",
    base: FinalRecords | None = None,
) -> FinalSummary:
    """A policy's final evaluation from per-camera evaluation records (default view, final views, moving
    paths), with its paired differences against π0's records ``base`` when given."""
    vs_base = None if base is None else paired_differences((default, views, paths), base, scenes)
    return FinalSummary(
        default=cell([default], scenes),
        views=cell(views, scenes),
        dynamic=cell(paths, scenes),
        vs_base=vs_base,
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
    # Table 2 compares fine-tunes on several views: viewpoint randomization, grid-K, a chosen set or plan
    grouped = any((cls := known_strategy(s.strategy)) is not None and cls.trains_on_several() for s in strategies)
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


def _over_theta(strategy: StrategyResult | None) -> float | None:
    final = strategy.final if strategy is not None else None
    return final.views.mean if final is not None and final.views is not None else None


def seed_summary(strategies: Sequence[StrategyResult | PlanResult], reference: str, seeds: Sequence[int]
                 ) -> SeedSummary:  # fmt: skip
    """Every entry of a run with ``seeds`` over its seeds: success over Θ per seed, the mean with Student's
    t interval over seeds, and the difference from ``reference`` per seed (every column of a seed meets
    the same cameras and scenes, so it is paired) with its t interval and p-value over seeds. A seed
    whose column (or the reference's) has no final evaluation yet is left out of the intervals."""
    by_seed = {(s.column, s.seed): s for s in strategies if s.column is not None}
    columns = list(dict.fromkeys(column for column, _ in by_seed))
    out = []
    for column in columns:
        rates = [_over_theta(by_seed.get((column, seed))) for seed in seeds]
        refs = [_over_theta(by_seed.get((reference, seed))) for seed in seeds]
        diffs = [None if r is None or f is None else r - f for r, f in zip(rates, refs, strict=True)]
        known = [r for r in rates if r is not None]
        paired = [d for d in diffs if d is not None]
        out.append(SeedColumn(
            column=column, seeds=list(seeds), per_seed=rates,
            over_seeds=_as_difference(over_repeats(known)) if known else None,
            vs_reference_per_seed=diffs if column != reference else [],
            vs_reference=_as_difference(over_repeats(paired)) if column != reference and paired else None,
        ))  # fmt: skip
    return SeedSummary(reference=reference, seeds=list(seeds), columns=out)
