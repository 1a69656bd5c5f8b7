"""Rollouts where they decide: successive halving among the columns of a final evaluation.

Today's final evaluation gives every column (π0 and each strategy's selection) the same rollouts at
every view, so a column that is clearly worse after a few rollouts still gets all of them. Successive
halving (Karnin, Koren & Somekh, ICML 2013; Jamieson & Talwalkar, AISTATS 2016) spends a budget of
rollouts in rounds instead: each column still in gets an equal share of the round's rollouts, then the
worse half by success so far is dropped, until one is left.

Rollouts are *pulls* in one order shared by every column: pull k is rollout ``k // V`` at view ``k % V``
(V views), so each round continues every survivor's sweep over the views and two columns' first n pulls
meet the same views and scenes (paired, as the fixed evaluation is). A column's pulls are a prefix of
that order, so a column's outcomes at ``n`` pulls are a prefix of its outcomes at any larger ``n``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from vantage.optim.selection import observed_order

#: the outcomes (0 or 1) of a column's pulls ``start`` … ``stop − 1``
Draw = Callable[[int, int, int], np.ndarray]


@dataclass(frozen=True)
class Allocation:
    """Where a budget went: the pick, every column's pulls and successes, and the columns each round kept."""

    pick: int
    pulls: tuple[int, ...]
    successes: tuple[int, ...]
    rounds: tuple[tuple[int, ...], ...]

    @property
    def rollouts(self) -> int:
        return sum(self.pulls)


def fixed_allocation(columns: int, pulls: int, draw: Draw) -> Allocation:
    """Today's design: ``pulls`` rollouts for every column; the pick is the best observed rate (ties: the
    project's one tie-break, :func:`vantage.optim.selection.observed_order`)."""
    successes = [int(draw(c, 0, pulls).sum()) for c in range(columns)]
    pick = observed_order([s / pulls for s in successes], [pulls] * columns)[0]
    return Allocation(pick, (pulls,) * columns, tuple(successes), (tuple(range(columns)),))


def successive_halving(columns: int, views: int, draw: Draw, max_sweeps: int, keep: float = 0.5) -> Allocation:
    """Sweeps (one rollout at each of ``views`` views) in rounds: every column still in gets one more
    sweep, then the better ``keep`` share (rounded up) by observed rate goes on, until one column is left
    or the survivors have ``max_sweeps`` sweeps (today's rollouts per view), when the best observed of them
    is the pick. Columns dropped early cost one sweep per round they were in."""
    if columns < 1 or max_sweeps < 1 or not 0 < keep < 1:
        raise ValueError(f"columns {columns}, max_sweeps {max_sweeps}, keep {keep}: give ≥ 1, ≥ 1 and 0 < keep < 1")
    pulls, successes = [0] * columns, [0] * columns
    alive = list(range(columns))
    kept: list[tuple[int, ...]] = []
    for sweep in range(max_sweeps):
        for c in alive:
            successes[c] += int(draw(c, pulls[c], pulls[c] + views).sum())
            pulls[c] += views
        order = observed_order([successes[c] / pulls[c] for c in alive], [pulls[c] for c in alive])
        last = sweep == max_sweeps - 1
        alive = [alive[i] for i in order[: 1 if last else max(1, math.ceil(keep * len(alive)))]]
        kept.append(tuple(alive))
        if len(alive) == 1:
            break
    return Allocation(alive[0], tuple(pulls), tuple(successes), tuple(kept))


def race(columns: int, views: int, draw: Draw, max_sweeps: int, z: float = 1.96) -> Allocation:
    """Sweeps in rounds, dropping only what the evidence rules out: after each sweep a column leaves when
    its Wilson upper bound (``z``) falls below the Wilson lower bound of the best observed column, until
    one is left or the survivors have ``max_sweeps`` sweeps, when the best observed of them is the pick
    (racing: Maron & Moore, NIPS 1993). A close field costs today's rollouts; a spread one far fewer."""
    from vantage.intervals import wilson_interval

    pulls, successes = [0] * columns, [0] * columns
    alive = list(range(columns))
    kept: list[tuple[int, ...]] = []
    for _ in range(max_sweeps):
        for c in alive:
            successes[c] += int(draw(c, pulls[c], pulls[c] + views).sum())
            pulls[c] += views
        bounds = {c: wilson_interval(successes[c] / pulls[c], pulls[c], z) for c in alive}
        leader = alive[observed_order([successes[c] / pulls[c] for c in alive], [pulls[c] for c in alive])[0]]
        alive = [c for c in alive if c == leader or bounds[c][1] >= bounds[leader][0]]
        kept.append(tuple(alive))
        if len(alive) == 1:
            break
    pick = alive[observed_order([successes[c] / pulls[c] for c in alive], [pulls[c] for c in alive])[0]]
    return Allocation(pick, tuple(pulls), tuple(successes), tuple(kept))


def binomial_draw(rates: np.ndarray, pulls: int, seed: int) -> Draw:
    """Draws from a landscape of per-view rates (``rates[column, view]``): pull k of a column is a
    Bernoulli draw at view ``k % V``, made once for all ``pulls`` (seeded by ``seed`` and the column), so
    every allocation reads a prefix of the same rollouts, looked at more or less. Columns draw
    independently (no scene effect shared between them)."""
    columns, views = rates.shape
    k = np.arange(pulls)
    outcomes = np.stack(
        [(np.random.default_rng([seed, c]).random(pulls) < rates[c, k % views]).astype(float) for c in range(columns)]
    )
    return lambda column, start, stop: outcomes[column, start:stop]


def allocation_quality(picks: Sequence[int], true_rates: np.ndarray) -> dict[str, float]:
    """How good a sequence of picks is on a landscape whose columns have ``true_rates``: the share that
    found the best column and the mean regret (the best true rate minus the pick's)."""
    picks = np.asarray(picks)
    best = float(true_rates.max())
    return {
        "best_share": float(np.mean(true_rates[picks] >= best - 1e-12)),
        "mean_regret": float(np.mean(best - true_rates[picks])),
    }
