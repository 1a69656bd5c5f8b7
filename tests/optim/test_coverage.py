"""Predicting a set's success from its members' per-view results, and the greedy covering set."""

import numpy as np
import pytest

from vantage.errors import VantageError
from vantage.optim.coverage import greedy_cover, per_view_rates, predicted_set_success, view_baseline
from vantage.optim.observations import Observation, ViewResult
from vantage.viewpoints import Viewpoint

# four fine-tunes (rows) at four objective views (columns): 0 and 1 teach the left views, 2 the right
# ones, 3 teaches nothing (π0's 0.2 everywhere)
RATES = np.array(
    [
        [0.9, 0.8, 0.2, 0.2],
        [0.85, 0.85, 0.2, 0.2],
        [0.2, 0.2, 0.7, 0.6],
        [0.2, 0.2, 0.2, 0.2],
    ]
)


def test_the_greedy_set_takes_complementary_views_over_two_that_teach_the_same():
    assert greedy_cover(RATES, 2, "max") == [0, 2]  # not [0, 1]: view 1 adds nothing view 0 gives
    assert greedy_cover(RATES, 2, "noisy_or") == [0, 2]
    assert greedy_cover(RATES, 1, "max") == [0]  # alone, the best on average


def test_max_takes_each_view_from_its_best_member_and_noisy_or_credits_two_half_teachers():
    assert predicted_set_success(RATES, [0, 2], "max") == pytest.approx(np.mean([0.9, 0.8, 0.7, 0.6]))
    assert predicted_set_success(RATES, [3], "max") == pytest.approx(0.2)
    half = np.array([[0.6, 0.2], [0.6, 0.2], [0.2, 0.2], [0.2, 0.2]])  # rows 0 and 1 each lift view 0 halfway
    assert view_baseline(half) == pytest.approx([0.2, 0.2])
    assert predicted_set_success(half, [0, 1], "max") == pytest.approx(0.4)
    # 1 − 0.8 · 0.5 · 0.5 = 0.8 at view 0, π0's 0.2 at view 1
    assert predicted_set_success(half, [0, 1], "noisy_or") == pytest.approx(0.5)
    assert predicted_set_success(half, [2], "noisy_or") == pytest.approx(0.2)  # at the baseline: no lift


def test_bad_sets_are_one_line_errors():
    with pytest.raises(VantageError, match="cannot choose 5 of 4 views"):
        greedy_cover(RATES, 5, "max")
    with pytest.raises(VantageError, match="empty set"):
        predicted_set_success(RATES, [], "max")
    with pytest.raises(VantageError, match="unknown coverage rule 'union'"):
        predicted_set_success(RATES, [0], "union")  # type: ignore[arg-type]


def test_per_view_rates_line_up_the_objective_views_and_refuse_results_without_them():
    a, b = Viewpoint(0, 0), Viewpoint(45, 15)
    first = Observation(Viewpoint(10, 0), 3, 8, (ViewResult(a, 3, 4), ViewResult(b, 0, 4)))
    second = Observation(Viewpoint(20, 0), 2, 8, (ViewResult(b, 2, 4), ViewResult(a, 0, 4)))  # other order
    views, rates = per_view_rates([first, second])
    assert views == [a, b]
    assert rates.tolist() == [[0.75, 0.0], [0.0, 0.5]]
    with pytest.raises(VantageError, match=r"needs per-view results, and view .* has none"):
        per_view_rates([first, Observation(Viewpoint(30, 0), 1, 8)])
    other = Observation(Viewpoint(30, 0), 1, 8, (ViewResult(a, 1, 4), ViewResult(Viewpoint(90, 45), 0, 4)))
    with pytest.raises(VantageError, match="other objective views"):
        per_view_rates([first, other])
