"""User input to a study checked before anything is written: counts, results, rows of observations."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

from vantage.errors import VantageError
from vantage.study.records import Trial, ViewResult
from vantage.viewpoints import Viewpoint


def parse_count(value: object, what: str) -> int:
    """A non-negative whole number from user input (int, integral float or string), else VantageError."""
    if isinstance(value, bool):
        raise VantageError(f"{what} = {value!r} is not a count: give a whole number ≥ 0")
    try:
        number = float(value) if not isinstance(value, int) else value
    except (TypeError, ValueError):
        raise VantageError(f"{what} = {value!r} is not a number: give a whole number ≥ 0") from None
    if isinstance(number, float) and (not math.isfinite(number) or not number.is_integer()):
        raise VantageError(f"{what} = {value!r} is not a whole number: give a count like 22")
    number = int(number)
    if number < 0:
        raise VantageError(f"{what} = {number} is negative: give a whole number ≥ 0")
    return number


def validate_result(successes: object, trials: object) -> tuple[int, int]:
    """``(successes, trials)`` as counts with 0 ≤ successes ≤ trials and trials ≥ 1, else VantageError."""
    s, n = parse_count(successes, "successes"), parse_count(trials, "trials")
    if n < 1:
        raise VantageError("trials = 0: an observation needs at least one trial")
    if s > n:
        raise VantageError(f"successes = {s} > trials = {n}: successes count the successful trials")
    return s, n


def _view(value: object, what: str) -> Viewpoint:
    if isinstance(value, str):
        return Viewpoint.parse(value)
    if isinstance(value, list | tuple) and len(value) == 2:
        try:
            return Viewpoint(float(value[0]), float(value[1]))
        except (TypeError, ValueError):
            pass
    raise VantageError(f"{what} = {value!r} is not a view: give [h, v] in degrees, e.g. [30, 15]")


def parse_per_view(value: object, objective: Sequence[Viewpoint] | None, where: str) -> tuple[ViewResult, ...]:
    """A row's ``per_view`` list as results, one per objective view of the study (each exactly once)."""
    if objective is None:
        raise VantageError(
            f"{where}: this study has no objective views, so it takes no per-view results: "
            "create it with --objective-views, or give successes and trials"
        )
    if not isinstance(value, list) or not value:
        raise VantageError(f"{where}: per_view must be a list of {{view, successes, trials}} objects")
    wanted = {(v.h, v.v) for v in objective}
    out: dict[tuple[float, float], ViewResult] = {}
    for item in value:
        if not isinstance(item, dict) or set(item) - {"view", "successes", "trials"}:
            raise VantageError(f"{where}: per_view entry {item!r} must hold only view, successes and trials")
        view = _view(item.get("view"), f"{where}: per_view view")
        key = (view.h, view.v)
        if key not in wanted:
            raise VantageError(f"{where}: view [{view}] is not one of the study's objective views: see `vantage "
                               "study status --json` (config.objective_views)")  # fmt: skip
        if key in out:
            raise VantageError(f"{where}: view [{view}] is given twice: give each objective view once")
        s, n = validate_result(item.get("successes"), item.get("trials"))
        out[key] = ViewResult(view, s, n)
    if missing := [v for v in objective if (v.h, v.v) not in out]:
        raise VantageError(f"{where}: per_view lacks {len(missing)} objective view(s), the first [{missing[0]}]: "
                           "give a result at every objective view")  # fmt: skip
    return tuple(out[(v.h, v.v)] for v in objective)


def _row_result(row: dict[str, object], objective: Sequence[Viewpoint] | None, where: str
                ) -> tuple[int, int, tuple[ViewResult, ...]]:  # fmt: skip
    """(successes, trials, per-view results) of one row: summed from ``per_view`` when it has one."""
    if row.get("per_view") is None:
        return (*validate_result(row.get("successes"), row.get("trials")), ())
    per_view = parse_per_view(row["per_view"], objective, where)
    s, n = sum(r.successes for r in per_view), sum(r.trials for r in per_view)
    given = (row.get("successes"), row.get("trials"))
    if given != (None, None) and validate_result(*given) != (s, n):
        raise VantageError(f"{where}: successes/trials {given[0]}/{given[1]} are not the sums of per_view ({s}/{n}): "
                           "give per_view alone")  # fmt: skip
    return s, n, per_view


def plan_observations(
    rows: Iterable[dict[str, object]],
    trials: Sequence[Trial],
    store_name: str,
    objective: Sequence[Viewpoint] | None = None,
) -> tuple[dict[int, tuple[int, int]], list[tuple[Viewpoint, int, int]], dict[int, tuple[ViewResult, ...]]]:
    """Check rows ``{"id", "successes", "trials"}`` (or ``{"view": [h, v], …}``) against the stored trials.

    A row may give ``per_view`` instead of successes and trials: a list of ``{"view", "successes",
    "trials"}`` at every one of the study's ``objective`` views; the row's result is their sums.
    Returns the results to write per suggestion id (a grouped suggestion's result goes to every
    member of its group), the observations at views of the user's own, and the per-view results by
    suggestion id. Repeating a stored result plans nothing; a different result for a done
    suggestion, a failed or unknown id, or a malformed row is a VantageError, so that a bad row
    writes nothing.
    """
    by_id = {t.id: t for t in trials}
    planned: dict[int, tuple[int, int]] = {}
    manual: list[tuple[Viewpoint, int, int]] = []
    per_view: dict[int, tuple[ViewResult, ...]] = {}
    for number, row in enumerate(rows, start=1):
        if not isinstance(row, dict):
            raise VantageError(f"observation {row!r} is not an object: give id, successes and trials")
        unknown = set(row) - {"id", "view", "successes", "trials", "per_view"}
        if unknown:
            raise VantageError(
                f"unknown field(s) {', '.join(sorted(unknown))}: use id, successes, trials (or per_view)"
            )
        where = f"observation {number}" + (f" (id {row['id']})" if row.get("id") not in (None, "") else "")
        s, n, views = _row_result(row, objective, where)
        if row.get("id") in (None, "") and row.get("view") is not None:
            if views:
                raise VantageError(f"{where}: per-view results need the id of a suggestion, not a view of your own")
            manual.append((_view(row["view"], "view"), s, n))
            continue
        tid = parse_count(row.get("id"), "id")
        if tid not in by_id:
            raise VantageError(f"unknown suggestion id {tid} in {store_name}: see `vantage study status`")
        trial = by_id[tid]
        if trial.state == "failed":
            raise VantageError(f"suggestion {tid} was marked failed: it takes no observation")
        for m in (t for t in by_id.values() if t.group == trial.group):
            prev = planned.get(m.id) or ((m.successes, m.trials) if m.state == "done" else None)
            if prev is not None and prev != (s, n):
                raise VantageError(
                    f"suggestion {m.id} already has {prev[0]}/{prev[1]}, not {s}/{n}: "
                    "an observation cannot be changed (create a new suggestion instead)"
                )
            told = per_view.get(m.id) or (m.per_view if m.state == "done" else ())
            if views and told and _by_view(told) != _by_view(views):
                raise VantageError(
                    f"suggestion {m.id} already has other per-view counts with the same sums: "
                    "an observation cannot be changed (create a new suggestion instead)"
                )
            if m.state != "done":
                planned[m.id] = (s, n)
                if views:
                    per_view[m.id] = views
    return planned, manual, per_view


def _by_view(results: Sequence[ViewResult]) -> dict[tuple[float, float], tuple[int, int]]:
    return {tuple(r.view.as_list()): (r.successes, r.trials) for r in results}
