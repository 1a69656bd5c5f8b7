"""A low-dimensional family of collection plans: K cameras on a ring of a given centre and spread.

A plan of K views is drawn from three numbers x ∈ [0, 1]³: the ring's centre c = (h, v) over Θ and
its radius s (``0 … MAX_SPREAD_DEG`` degrees); view k sits at c + s (cos a_k, sin a_k), a_k = 2πk/K + π/4,
clipped to Θ (one view, K = 1, is the centre itself). Θ's degrees are the same on both axes, so the
ring is round on the hemisphere's angle grid. With a finite candidate set each view moves to the
nearest candidate the plan does not already hold, so a plan's K views are distinct.

A search over plans does not model x itself: it models a plan's **features**, the centroid of its
views (in ν) and their spread (the root-mean-square distance of the views from the centroid, in
degrees over ``MAX_SPREAD_DEG``), which any set of views has, however it was made. Clipping and
snapping change a plan's views, not the meaning of its features, and a study store that holds only
views rebuilds them exactly. Why this family: on a recorded landscape of single views, success
changes a lot from one mount to the next, while spreading the data over a few views keeps helping;
the success of a plan should vary more smoothly with where its cameras are centred and how far they
spread than with any one mount.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.stats import qmc

from vantage.optim.space import DEGREE_SCALE, round_view, views_to_unit
from vantage.viewpoints import H_RANGE, V_RANGE, Viewpoint

#: the largest ring radius a plan may have, in degrees (half of Θ's horizontal span)
MAX_SPREAD_DEG = 90.0
#: a plan's feature vector: centroid ν_h, centroid ν_v, spread / MAX_SPREAD_DEG
N_PLAN_FEATURES = 3
_NU_TO_DEG = 90.0  # ν distances × DEGREE_SCALE × this are degrees (h spans 180° over ν_h's 1, v 90°)


def ring_views(x: Sequence[float], k: int) -> list[Viewpoint]:
    """The K views of plan parameters ``x`` = (centre ν_h, centre ν_v, spread fraction), before snapping."""
    h0 = H_RANGE[0] + (H_RANGE[1] - H_RANGE[0]) * float(x[0])
    v0 = V_RANGE[0] + (V_RANGE[1] - V_RANGE[0]) * float(x[1])
    if k == 1:
        return [round_view(Viewpoint(h0, v0))]
    radius = MAX_SPREAD_DEG * float(x[2])
    views = []
    for i in range(k):
        angle = 2.0 * math.pi * i / k + math.pi / 4.0
        h = min(max(h0 + radius * math.cos(angle), H_RANGE[0]), H_RANGE[1])
        v = min(max(v0 + radius * math.sin(angle), V_RANGE[0]), V_RANGE[1])
        views.append(round_view(Viewpoint(h, v)))
    return views


def snap_to_candidates(views: Sequence[Viewpoint], candidates: Sequence[Viewpoint]) -> list[Viewpoint]:
    """Each view moved to the nearest candidate (in degrees) that the plan does not already hold."""
    cand = views_to_unit(candidates).numpy() * DEGREE_SCALE
    taken: set[int] = set()
    out = []
    for view in views:
        dist = np.linalg.norm(cand - np.array(view.to_unit()) * DEGREE_SCALE, axis=1)
        for i in np.argsort(dist, kind="stable"):
            if int(i) not in taken or len(taken) >= len(candidates):
                taken.add(int(i))
                out.append(candidates[int(i)])
                break
    return out


def plan_views(x: Sequence[float], k: int, candidates: Sequence[Viewpoint] | None = None) -> tuple[Viewpoint, ...]:
    """A plan's views from its parameters: the ring, snapped to ``candidates`` when there are any."""
    views = ring_views(x, k)
    if candidates:
        views = snap_to_candidates(views, candidates)
    return tuple(views)


def plan_features(views: Sequence[Viewpoint]) -> np.ndarray:
    """(centroid ν_h, centroid ν_v, spread / MAX_SPREAD_DEG) of any set of views: what a plan search models."""
    nu = views_to_unit(list(views)).numpy()
    centroid = nu.mean(axis=0)
    spread_deg = float(np.sqrt((((nu - centroid) * DEGREE_SCALE * _NU_TO_DEG) ** 2).sum(axis=1).mean()))
    return np.array([centroid[0], centroid[1], min(spread_deg / MAX_SPREAD_DEG, 1.0)])


def plan_key(views: Sequence[Viewpoint]) -> frozenset[Viewpoint]:
    """What makes two plans the same fine-tune: their set of views, in any order."""
    return frozenset(round_view(v) for v in views)


def parameter_points(n: int, seed: int) -> np.ndarray:
    """The first ``n`` points (n × 3) of a seeded scrambled Sobol sequence over the plan parameters."""
    m = max(1, math.ceil(math.log2(max(n, 2))))
    return qmc.Sobol(d=N_PLAN_FEATURES, scramble=True, seed=seed).random_base2(m)[:n]
