"""The ring family of collection plans: views from (centre, spread), snapping, and the features a search models."""

import math

import numpy as np
import pytest

from vantage.optim.plan_family import (
    MAX_SPREAD_DEG,
    parameter_points,
    plan_features,
    plan_key,
    plan_views,
    ring_views,
    snap_to_candidates,
)
from vantage.viewpoints import Viewpoint


def test_a_ring_inside_theta_is_centred_where_its_parameters_say_with_their_spread() -> None:
    x = (0.5, 0.5, 20.0 / MAX_SPREAD_DEG)  # centre (0, 0), radius 20°
    views = ring_views(x, 4)
    assert len(set(views)) == 4
    assert all(math.hypot(v.h, v.v) == pytest.approx(20.0, abs=0.02) for v in views)
    assert plan_features(views) == pytest.approx([0.5, 0.5, 20.0 / MAX_SPREAD_DEG], abs=1e-3)
    assert ring_views((0.75, 0.25, 0.9), 1) == [Viewpoint(45.0, -22.5)]  # one view: the centre
    assert plan_features([Viewpoint(45.0, -22.5)]) == pytest.approx([0.75, 0.25, 0.0])


def test_a_ring_past_theta_is_clipped_and_its_features_say_where_its_views_are() -> None:
    views = ring_views((1.0, 1.0, 0.5), 4)  # centred on Θ's corner (90, 45), radius 45°
    assert all(-90 <= v.h <= 90 and -45 <= v.v <= 45 for v in views)
    centroid_h, centroid_v, spread = plan_features(views)
    assert centroid_h < 1.0 and centroid_v < 1.0 and 0 < spread < 0.5  # pulled in from the corner


def test_snapping_gives_distinct_nearest_candidates() -> None:
    candidates = [Viewpoint(h, v) for h in (-60.0, 0.0, 60.0) for v in (-30.0, 0.0, 30.0)]
    snapped = snap_to_candidates([Viewpoint(1, 1), Viewpoint(-1, -1), Viewpoint(55, 28)], candidates)
    assert snapped[0] == Viewpoint(0, 0) and snapped[2] == Viewpoint(60, 30)
    assert snapped[1] != snapped[0] and snapped[1] in candidates  # the nearest one not taken
    tight = plan_views((0.5, 0.5, 0.0), 4, candidates)  # four views on one spot: four distinct candidates
    assert len(set(tight)) == 4 and Viewpoint(0, 0) in tight


def test_a_plan_is_its_set_of_views_and_the_parameter_design_is_seeded() -> None:
    a = [Viewpoint(0, 0), Viewpoint(30, 15)]
    assert plan_key(a) == plan_key(a[::-1])
    assert plan_features(a) == pytest.approx(plan_features(a[::-1]))
    assert np.array_equal(parameter_points(16, 3), parameter_points(16, 3))
    assert not np.array_equal(parameter_points(16, 3), parameter_points(16, 4))
    assert np.array_equal(parameter_points(8, 3), parameter_points(16, 3)[:8])  # prefixes agree
