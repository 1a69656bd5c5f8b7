"""Θ as the optimizer sees it: the unit square ν ∈ [0, 1]², rounded views, designs and grids.

The optimizer works on ν = (h/180 + 0.5, v/90 + 0.5) (:meth:`Viewpoint.to_unit`); the helpers here
convert whole batches between views and ν, round views so that they print, store and replay
exactly, and lay out the space-filling point sets the strategies start from.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import torch
from scipy.stats import qmc

from vantage.viewpoints import Viewpoint

VIEW_DECIMALS = 2  # views are rounded to 0.01° so that they print, store and replay exactly
DEGREE_SCALE = np.array([2.0, 1.0])  # ν distances × this are proportional to degrees (h spans 180°, v 90°)


def round_view(view: Viewpoint) -> Viewpoint:
    """``view`` rounded to :data:`VIEW_DECIMALS` decimals of a degree."""
    return Viewpoint(round(view.h, VIEW_DECIMALS), round(view.v, VIEW_DECIMALS))


def unit_to_views(nu: np.ndarray) -> list[Viewpoint]:
    """The rounded views of an n × 2 array of ν (clipped to [0, 1]²)."""
    return [round_view(Viewpoint.from_unit(np.clip(row, 0.0, 1.0))) for row in np.asarray(nu, dtype=float)]


def views_to_unit(views: Sequence[Viewpoint]) -> torch.Tensor:
    """The n × 2 double tensor of the views' ν, the GP's inputs."""
    return torch.tensor([v.to_unit() for v in views], dtype=torch.double).reshape(-1, 2)


def derived_seed(*parts: int) -> int:
    """A 31-bit seed derived from integers (numpy SeedSequence: independent streams per tuple)."""
    return int(np.random.SeedSequence([int(p) for p in parts]).generate_state(1)[0] & 0x7FFFFFFF)


def design_points(kind: str, n: int, seed: int) -> np.ndarray:
    """The first n points (n × 2 in [0, 1]²) of a seeded random or scrambled-Sobol sequence; prefixes agree."""
    if kind == "sobol":
        m = max(1, math.ceil(math.log2(max(n, 1))))
        return qmc.Sobol(d=2, scramble=True, seed=seed).random_base2(m)[:n]
    return np.random.default_rng(seed).random((n, 2))


def grid_shape(budget: int) -> tuple[int, int]:
    """n_h × n_v ≥ budget with cells as square in degrees as possible (h spans 180°, v 90°)."""
    best: tuple[float, int, int] | None = None
    for n_v in range(1, budget + 1):
        n_h = math.ceil(budget / n_v)
        waste = n_h * n_v - budget
        aspect = abs(math.log((180.0 / n_h) / (90.0 / n_v)))
        score = waste / budget + aspect
        if best is None or score < best[0]:
            best = (score, n_h, n_v)
    assert best is not None
    return best[1], best[2]


def farthest_point_order(nu: np.ndarray, start: int) -> list[int]:
    """Greedy maximin ordering of points (in degrees-scaled coordinates), starting at index ``start``."""
    pts = np.asarray(nu, dtype=float) * DEGREE_SCALE
    order = [start]
    dist = np.linalg.norm(pts - pts[start], axis=1)
    while len(order) < len(pts):
        nxt = int(np.argmax(dist))
        order.append(nxt)
        dist = np.minimum(dist, np.linalg.norm(pts - pts[nxt], axis=1))
    return order


def space_filling_grid(budget: int) -> list[Viewpoint]:
    """A cell-centred grid of ``budget`` views, ordered so that every prefix is spread over Θ."""
    n_h, n_v = grid_shape(budget)
    hs = (np.arange(n_h) + 0.5) / n_h
    vs = (np.arange(n_v) + 0.5) / n_v
    nu = np.array([(h, v) for v in vs for h in hs])
    centre = int(np.argmin(np.linalg.norm(nu - 0.5, axis=1)))
    order = farthest_point_order(nu, centre)[:budget]
    return unit_to_views(nu[order])


def dense_domain(n: int = 41) -> torch.Tensor:
    """An n × n grid over [0, 1]² (n² × 2), where a surrogate is read when no candidate set is given."""
    g = torch.linspace(0, 1, n, dtype=torch.double)
    return torch.cartesian_prod(g, g)
