"""Intervals of success over views under each scene design: right width, right coverage, paired differences."""

import numpy as np
import pytest

from vantage.intervals import (
    independent_draws,
    outcomes_of,
    over_views,
    paired_difference,
    t_quantile,
    wilson_interval,
)


def _outcomes(matrix: np.ndarray) -> dict[int, dict[int, float]]:
    """camera × rollout outcomes as the intervals take them."""
    return {j: {i: float(y) for i, y in enumerate(row)} for j, row in enumerate(matrix)}


def _scene_driven(rng: np.random.Generator, cameras: int, rollouts: int, shared: bool) -> np.ndarray:
    """A policy whose success depends on the scene, not on the view: a scene's success probability is
    uniform over [0, 1]; a shared design shows one scene to every camera, per-view scenes one per cell."""
    p = rng.random((1, rollouts)).repeat(cameras, 0) if shared else rng.random((cameras, rollouts))
    return (rng.random((cameras, rollouts)) < p).astype(float)


def test_per_view_scenes_get_the_wilson_interval_of_the_pooled_count():
    matrix = np.zeros((26, 4))
    matrix[:7, 0] = 1
    iv = over_views(_outcomes(matrix), "per_view")
    assert iv.mean == pytest.approx(7 / 104) and (iv.low, iv.high) == pytest.approx(wilson_interval(7 / 104, 104))
    assert iv.clusters == 104 and iv.method == "wilson"


def test_shared_scenes_cover_the_spread_of_a_scene_driven_policy_where_wilson_does_not():
    """26 views × 4 scenes, 400 repetitions: the clustered interval covers the true mean (0.5) near its
    nominal 95% (93% over 3,000 repetitions: Student's t on 4 bounded draws); Wilson on the 104 pooled
    rollouts, which treats them as independent, covers it about half the time."""
    rng = np.random.default_rng(0)
    clustered, wilson = [], []
    for _ in range(400):
        iv = over_views(_outcomes(_scene_driven(rng, 26, 4, shared=True)), "shared")
        clustered.append(iv.low <= 0.5 <= iv.high)
        low, high = wilson_interval(iv.mean, 104)
        wilson.append(low <= 0.5 <= high)
    assert np.mean(clustered) >= 0.9
    assert np.mean(wilson) < 0.6


def test_per_view_scenes_make_the_same_policy_measurable_with_the_same_rollouts():
    """The same scene-driven policy under per-view scenes: Wilson covers, and the interval is far narrower
    than the shared design's at equal rollouts."""
    rng = np.random.default_rng(1)
    covered, widths = [], {"per_view": [], "shared": []}
    for _ in range(300):
        for design in widths:
            iv = over_views(_outcomes(_scene_driven(rng, 26, 4, shared=design == "shared")), design)
            widths[design].append(iv.high - iv.low)
            if design == "per_view":
                covered.append(iv.low <= 0.5 <= iv.high)
    assert np.mean(covered) >= 0.93
    assert np.mean(widths["shared"]) > 3 * np.mean(widths["per_view"])


def test_a_shared_interval_is_never_narrower_than_wilson_and_does_not_collapse_at_zero():
    iv = over_views(_outcomes(np.zeros((8, 2))), "shared")
    assert iv.low == 0.0 and iv.high == pytest.approx(wilson_interval(0.0, 16)[1]) and iv.high > 0.1
    same = np.tile([[1.0, 0.0, 1.0, 0.0]], (8, 1))  # every view agrees on every scene: 4 draws, not 32
    shared, independent = over_views(_outcomes(same), "shared"), over_views(_outcomes(same), "per_view")
    assert shared.high - shared.low > 2 * (independent.high - independent.low)
    assert shared.stderr == pytest.approx(np.std([1, 0, 1, 0], ddof=1) / 2)
    assert shared.high - shared.mean == pytest.approx(min(0.5, t_quantile(3) * shared.stderr))


def test_paired_differences_cluster_like_the_design():
    a = np.tile([[1.0, 1.0, 0.0, 0.0]], (10, 1))
    b = np.zeros((10, 4))
    shared = paired_difference(_outcomes(a), _outcomes(b), "shared")
    independent = paired_difference(_outcomes(a), _outcomes(b), "per_view")
    assert shared.mean == independent.mean == pytest.approx(0.5)
    assert shared.clusters == 4 and independent.clusters == 40
    assert shared.low < 0 < shared.high  # 2 of 4 scenes: no evidence
    assert independent.low > 0  # 20 of 40 independent pairs: clear
    with pytest.raises(ValueError, match="no rollout in both"):
        paired_difference({0: {0: 1.0}}, {0: {1: 0.0}}, "per_view")
    with pytest.raises(ValueError, match="in one evaluation only"):
        paired_difference({0: {0: 1.0}}, {0: {0: 0.0}, 1: {0: 1.0}}, "per_view")


def test_records_and_designs_are_checked():
    record = {"camera": "0,0", "rollouts": [{"rollout": 0, "success": True}, {"rollout": 1, "success": False}]}
    assert outcomes_of([record]) == {"0,0": {0: 1.0, 1: 0.0}}
    with pytest.raises(ValueError, match="no per-rollout outcomes"):
        outcomes_of([{"camera": "0,0", "successes": 1, "trials": 2}])
    with pytest.raises(ValueError, match="use per_view or shared"):
        over_views(_outcomes(np.ones((2, 2))), "mixed")
    assert independent_draws(104, 26, "per_view") == 104 and independent_draws(104, 26, "shared") == 4
