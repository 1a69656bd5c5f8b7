"""Synthetic success landscapes f(h, v) ∈ [0, 1] over Θ with known optima.

Each maps a view in degrees to the true success rate of "the policy fine-tuned on that view"; an
evaluation draws Binomial(trials, f) successes. They are deterministic functions (no state), shipped
with their optimum (found on a 0.5° grid) as BoTorch ships its test functions, so the optimizer's
tests and the replays share one definition (:mod:`vantage.landscapes.replay` runs a strategy on one).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


def _bump(h: float, v: float, h0: float, v0: float, sh: float, sv: float) -> float:
    return math.exp(-0.5 * (((h - h0) / sh) ** 2 + ((v - v0) / sv) ** 2))


def narrow_peak(h: float, v: float) -> float:
    """One narrow peak at the default view (0, 0) on a low plateau: only views near π0's own camera help."""
    return 0.12 + 0.72 * _bump(h, v, 0.0, 0.0, 14.0, 9.0) + 0.08 * _bump(h, v, -60.0, 25.0, 30.0, 20.0)


def broad_regions(h: float, v: float) -> float:
    """Two broad good regions of different height (left-low views vs right-high views), a poor middle."""
    return 0.08 + 0.62 * _bump(h, v, 50.0, -20.0, 30.0, 18.0) + 0.45 * _bump(h, v, -55.0, 25.0, 28.0, 16.0)


def ridge(h: float, v: float) -> float:
    """A diagonal ridge v = 0.35 h − 5 of good views, highest at h ≈ 35 (an arc of similar camera heights)."""
    dist = (v - (0.35 * h - 5.0)) / math.sqrt(1.0 + 0.35**2)
    along = 0.55 + 0.45 * math.exp(-0.5 * ((h - 35.0) / 40.0) ** 2)
    return 0.05 + 0.8 * math.exp(-0.5 * (dist / 6.0) ** 2) * along


def smooth(h: float, v: float) -> float:
    """One smooth broad optimum away from the default view (the done-when test's landscape)."""
    return 0.15 + 0.65 * _bump(h, v, 35.0, 12.0, 40.0, 22.0)


@dataclass(frozen=True)
class Landscape:
    """A named landscape and its maximum over Θ."""

    name: str
    f: Callable[[float, float], float]
    optimum: float

    def __call__(self, h: float, v: float) -> float:
        return self.f(h, v)


def _max_on_grid(f: Callable[[float, float], float], n: int = 361) -> float:
    hs = np.linspace(-90.0, 90.0, n)
    vs = np.linspace(-45.0, 45.0, (n + 1) // 2)
    return float(max(f(h, v) for h in hs for v in vs))


LANDSCAPES: dict[str, Landscape] = {
    f.__name__: Landscape(f.__name__, f, _max_on_grid(f)) for f in (narrow_peak, broad_regions, ridge, smooth)
}
