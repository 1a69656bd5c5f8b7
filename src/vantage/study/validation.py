"""User input to a study checked before anything is written: counts, results, rows of observations."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

from vantage.errors import VantageError
from vantage.study.records import Trial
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


def plan_observations(
    rows: Iterable[dict[str, object]], trials: Sequence[Trial], store_name: str
) -> tuple[dict[int, tuple[int, int]], list[tuple[Viewpoint, int, int]]]:
    """Check rows ``{"id", "successes", "trials"}`` (or ``{"view": [h, v], …}``) against the stored trials.

    Returns the results to write per suggestion id (a grouped suggestion's result goes to every
    member of its group) and the observations at views of the user's own. Repeating a stored
    result plans nothing; a different result for a done suggestion, a failed or unknown id, or a
    malformed row is a VantageError, so that a bad row writes nothing.
    """
    by_id = {t.id: t for t in trials}
    planned: dict[int, tuple[int, int]] = {}
    manual: list[tuple[Viewpoint, int, int]] = []
    for row in rows:
        if not isinstance(row, dict):
            raise VantageError(f"observation {row!r} is not an object: give id, successes and trials")
        unknown = set(row) - {"id", "view", "successes", "trials"}
        if unknown:
            raise VantageError(f"unknown field(s) {', '.join(sorted(unknown))}: use id, successes, trials")
        s, n = validate_result(row.get("successes"), row.get("trials"))
        if row.get("id") in (None, "") and row.get("view") is not None:
            view = row["view"]
            view = Viewpoint.parse(view) if isinstance(view, str) else Viewpoint(*view)  # type: ignore[misc]
            manual.append((view, s, n))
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
            if m.state != "done":
                planned[m.id] = (s, n)
    return planned, manual
