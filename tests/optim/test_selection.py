"""The final choice among observed views: best observed, or the GP's posterior mean."""

from __future__ import annotations

import pytest

from vantage.optim.models import GPConfig
from vantage.optim.observations import Observation
from vantage.optim.selection import choose
from vantage.viewpoints import Viewpoint

# one view drew 2/2; a region of well-measured views around (40, 10) succeeds 85–90%; the rest fail mostly
VIEWS = [Viewpoint(-70, -30), Viewpoint(40, 10), Viewpoint(45, 15), Viewpoint(35, 5), Viewpoint(-20, 30),
         Viewpoint(80, -40), Viewpoint(0, 0)]  # fmt: skip
SUCCESSES = [2, 18, 17, 18, 4, 3, 5]
TRIALS = [2, 20, 20, 20, 20, 20, 20]
OBSERVED = [Observation(v, s, n) for v, s, n in zip(VIEWS, SUCCESSES, TRIALS, strict=True)]


def test_best_observed_takes_the_luckiest_view() -> None:
    pick = choose(OBSERVED, "best_observed", GPConfig())
    assert (pick.index, pick.estimate, pick.rule) == (0, 1.0, "best_observed")


def test_posterior_mean_prefers_the_well_measured_region() -> None:
    pick = choose(OBSERVED, "posterior_mean", GPConfig())
    assert pick.rule == "posterior_mean" and pick.index in (1, 3)  # one of the two 18/20 in the region
    assert 0.75 < pick.estimate < 0.95
    again = choose(OBSERVED, "posterior_mean", GPConfig())
    assert again == pick  # deterministic


@pytest.mark.parametrize("rule", ["best_observed", "posterior_mean"])
def test_one_observation_or_none(rule) -> None:
    assert choose([], rule, GPConfig()) is None
    single = choose(OBSERVED[:1], rule, GPConfig())
    assert (single.index, single.rule) == (0, "best_observed")  # no GP to fit: the rule says so


def test_lower_confidence_bound_prefers_the_well_measured_region() -> None:
    lucky = [Observation(Viewpoint(-70, -30), 3, 3), *OBSERVED[1:]]  # a lone 3/3 far from the rest
    pick = choose(lucky, "posterior_lcb", GPConfig())
    assert pick.rule == "posterior_lcb" and pick.index in (1, 3)
    assert 0.75 < pick.estimate < 0.95  # the estimate is the posterior mean, not the bound
