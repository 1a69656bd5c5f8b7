"""How many rollouts a final evaluation needs: allocations replayed on a recorded landscape's per-view counts.

Each recorded mount is a column; its recorded rate at each objective view is taken as the truth, and
every replay draws each column's rollouts once (:func:`vantage.evaluation.allocation.binomial_draw`),
so the allocations compared in one replay read the same rollouts. Arms:

- ``fixed``: today's design, the landscape's rollouts per view for every column;
- ``fixed-half``: half of them for every column (the naive way to spend half);
- ``halving``: successive halving in sweeps, capped at today's rollouts per view;
- ``halving-2x``: the same, capped at twice today's (the finalists get more, the field still less);
- ``halving-2x-keep0.45``: the same with 45% of the columns kept each round (rounded up), the largest
  share that keeps 21 columns' budget under half of today's (21 → 10 → 5 → 3 → 2 → 1: 41 sweeps of 84),
  chosen by that count alone, not by the replays' outcomes;
- ``race``: sweeps until the Wilson intervals rule a column out, capped at today's rollouts.

A decision is the pick: the column the allocation would report as best. It is scored against the
landscape's truth (did it find the best mount; how far below the best is its pick), and each arm's
scores are paired with ``fixed``'s over replays (mean difference, Student's t interval over replays).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vantage.errors import SettingError
from vantage.evaluation.allocation import (
    Allocation,
    Draw,
    binomial_draw,
    fixed_allocation,
    race,
    successive_halving,
)
from vantage.intervals import over_repeats
from vantage.landscapes.recorded import VERSION, read_landscape

#: arm name → the allocation of (columns, views, draw, today's rollouts per view)
ARMS: dict[str, Callable[[int, int, Draw, int], Allocation]] = {
    "fixed": lambda c, v, draw, n: fixed_allocation(c, n * v, draw),
    "fixed-half": lambda c, v, draw, n: fixed_allocation(c, max(1, n // 2) * v, draw),
    "halving": lambda c, v, draw, n: successive_halving(c, v, draw, n),
    "halving-2x": lambda c, v, draw, n: successive_halving(c, v, draw, 2 * n),
    "halving-2x-keep0.45": lambda c, v, draw, n: successive_halving(c, v, draw, 2 * n, keep=0.45),
    "race": lambda c, v, draw, n: race(c, v, draw, n),
}


def per_view_rates(path: str | Path) -> tuple[np.ndarray, int]:
    """A version-2 landscape's rates as ``rates[mount, view]`` and its rollouts per view."""
    records = read_landscape(path, min_version=VERSION)["views"]
    rates = np.array([[r["successes"] / r["trials"] for r in record["per_view"]] for record in records])
    rollouts = min(r["trials"] for record in records for r in record["per_view"])
    return rates, int(rollouts)


def replay_allocations(
    rates: np.ndarray, rollouts: int, arms: Sequence[str], replays: int, seed: int = 0, columns: int | None = None
) -> dict:
    """Every arm on ``replays`` replays of the landscape ``rates`` (today: ``rollouts`` per view): the
    rollouts each spent, how often it picked the best column, its mean regret and how often it agreed
    with ``fixed``'s pick, each paired against ``fixed`` over the replays. ``columns``: each replay's
    columns are that many mounts drawn at random (a run compares a few columns, not every mount);
    default: every mount."""
    unknown = sorted(set(arms) - set(ARMS))
    if unknown:
        raise SettingError("arms", ",".join(unknown), f"not an allocation: choose from {', '.join(ARMS)}")
    if replays < 2:
        raise SettingError("replays", replays, "give 2 or more (an interval needs repeats)")
    mounts, views = rates.shape
    columns = mounts if columns is None else columns
    if not 2 <= columns <= mounts:
        raise SettingError("columns", columns, f"give 2 to {mounts} (the landscape's mounts)")
    longest = 2 * rollouts * views  # the longest any arm looks (halving-2x's finalists)
    arms = ["fixed", *[arm for arm in arms if arm != "fixed"]]  # the baseline first, once
    picks: dict[str, list[int]] = {arm: [] for arm in arms}
    spent: dict[str, list[int]] = {arm: [] for arm in arms}
    found: dict[str, list[float]] = {arm: [] for arm in arms}
    regret: dict[str, list[float]] = {arm: [] for arm in arms}
    for r in range(replays):
        chosen = np.sort(np.random.default_rng([seed, r, 1]).permutation(mounts)[:columns])
        truth = rates[chosen].mean(axis=1)
        draw = binomial_draw(rates[chosen], longest, seed=r + seed * 1_000_003)
        for arm in arms:
            allocation = ARMS[arm](columns, views, draw, rollouts)
            picks[arm].append(int(chosen[allocation.pick]))
            spent[arm].append(allocation.rollouts)
            found[arm].append(float(truth[allocation.pick] >= truth.max() - 1e-12))
            regret[arm].append(float(truth.max() - truth[allocation.pick]))
    out: dict[str, Any] = {"mounts": mounts, "columns": columns, "views": views, "rollouts_per_view": rollouts,
                           "replays": replays, "arms": {}}  # fmt: skip
    for arm in arms:
        agree = np.array(picks[arm]) == np.array(picks["fixed"])
        paired = arm != "fixed"
        found_diff = np.array(found[arm]) - np.array(found["fixed"])
        regret_diff = np.array(regret[arm]) - np.array(regret["fixed"])
        out["arms"][arm] = {
            "rollouts": float(np.mean(spent[arm])),
            "rollouts_share": float(np.mean(spent[arm]) / np.mean(spent["fixed"])),
            "found_best": float(np.mean(found[arm])),
            "mean_regret": float(np.mean(regret[arm])),
            "agrees_with_fixed": float(agree.mean()),
            "found_best_minus_fixed": over_repeats(list(found_diff)).as_dict() if paired else None,
            "regret_minus_fixed": over_repeats(list(regret_diff)).as_dict() if paired else None,
        }
    return out


def allocation_table(results: dict[str, dict]) -> str:
    """One row per landscape and arm: rollouts spent, share of today's, best found, regret, both against fixed."""
    lines = [
        "| landscape | allocation | rollouts (share of fixed) | finds the best mount | − fixed (95%) "
        "| mean regret (points) | − fixed (95%) | same pick as fixed |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for name, result in results.items():
        for arm, a in result["arms"].items():
            found, regret = _difference(a["found_best_minus_fixed"], 1), _difference(a["regret_minus_fixed"], 2)
            lines.append(
                f"| {name} | {arm} | {a['rollouts']:.0f} ({a['rollouts_share']:.0%}) | {a['found_best']:.1%} "
                f"| {found} | {100 * a['mean_regret']:.2f} | {regret} | {a['agrees_with_fixed']:.0%} |"
            )
    return "\n".join(lines)


def _difference(diff: dict[str, float] | None, digits: int) -> str:
    """A paired difference in points with its interval, or a dash for the baseline itself."""
    if diff is None:
        return "–"
    mean, low, high = (100 * diff[k] for k in ("mean", "low", "high"))
    return f"{mean:+.{digits}f} [{low:+.{digits}f}, {high:+.{digits}f}]"
