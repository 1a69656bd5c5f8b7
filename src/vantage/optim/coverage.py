"""Which K views cover the objective's views best *together*, predicted from single-view fine-tunes.

A fine-tune on one view θ_i, evaluated at every objective view φ_j, gives a per-view success
P_ij. A fine-tune on a set S of views is predicted from its members' rows in one of two ways:

* ``max``: Ĵ(S) = (1/M) Σ_j max_{i ∈ S} P_ij — at each view the set does as well as its best
  member there, and no better (no view's data helps another's). Monotone and submodular, so the
  greedy set is within 1 − 1/e of the best set under this model (Nemhauser, Wolsey & Fisher, 1978).
* ``noisy_or``: each member independently *lifts* view j out of failure,

      Ĵ(S) = (1/M) Σ_j 1 − (1 − b_j) Π_{i ∈ S} (1 − ℓ_ij),   ℓ_ij = clip((P_ij − b_j) / (1 − b_j), 0, 1),

  with b_j the success at φ_j that owes nothing to any fine-tune's own view (π0's), estimated as the
  lower quartile of P_·j over the fine-tunes (most of them were shot far from φ_j). Two views that
  each half-teach a view add up; ``max`` would not credit that.

Either way the set is built greedily: the member that raises Ĵ most joins, K times.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np

from vantage.errors import VantageError
from vantage.optim.composite import per_view_matrix
from vantage.optim.observations import Observation
from vantage.viewpoints import Viewpoint

CoverageRule = Literal["max", "noisy_or"]
#: which quantile of a view's per-fine-tune successes estimates the success it has without its own data
BASELINE_QUANTILE = 0.25


def per_view_rates(observations: Sequence[Observation]) -> tuple[list[Viewpoint], np.ndarray]:
    """The objective views (the first observation's order) and the N × M observed per-view success rates."""
    if not observations:
        raise VantageError("no fine-tune results to choose a set from")
    missing = [o.view for o in observations if not o.per_view]
    if missing:
        raise VantageError(
            f"choosing a covering set needs per-view results, and view {missing[0]} has none: "
            "observe with --from a file of per_view lists"
        )
    rows = [[(r.view.as_list(), r.successes, r.trials) for r in o.per_view] for o in observations]
    try:
        views, successes, trials = per_view_matrix(rows)
    except ValueError:  # a row for other views than the first's: name its fine-tune
        first = {r.view for r in observations[0].per_view}
        bad = next(
            o.view for o in observations if len(o.per_view) != len(first) or {r.view for r in o.per_view} - first
        )
        raise VantageError(f"the result of view {bad} is for other objective views than the first's") from None
    return [Viewpoint(h, v) for h, v in views], (successes / trials).numpy()


def view_baseline(rates: np.ndarray) -> np.ndarray:
    """b_j: each view's success without its own data, the lower quartile of its column (module docstring)."""
    return np.quantile(rates, BASELINE_QUANTILE, axis=0)


def predicted_set_success(rates: np.ndarray, members: Sequence[int], rule: CoverageRule) -> float:
    """Ĵ(S) of the rows ``members`` of ``rates`` (N × M) under ``rule`` (module docstring)."""
    if not members:
        raise VantageError("an empty set has no predicted success")
    rows = rates[list(members)]
    if rule == "max":
        return float(rows.max(axis=0).mean())
    if rule == "noisy_or":
        base = view_baseline(rates)
        room = np.maximum(1.0 - base, 1e-9)
        lift = np.clip((rows - base) / room, 0.0, 1.0)
        return float((1.0 - (1.0 - base) * np.prod(1.0 - lift, axis=0)).mean())
    raise VantageError(f"unknown coverage rule {rule!r}: use max or noisy_or")


def greedy_cover(rates: np.ndarray, size: int, rule: CoverageRule) -> list[int]:
    """``size`` rows of ``rates`` chosen one at a time, each the one that raises Ĵ most (ties: the earlier row)."""
    if size < 1 or size > len(rates):
        raise VantageError(f"cannot choose {size} of {len(rates)} views: give 1 ≤ K ≤ the views fine-tuned")
    chosen: list[int] = []
    for _ in range(size):
        rest = [i for i in range(len(rates)) if i not in chosen]
        gains = [predicted_set_success(rates, [*chosen, i], rule) for i in rest]
        chosen.append(rest[int(np.argmax(gains))])
    return chosen
