"""Sample efficiency: vantage against random and grid search on a smooth 2-D success landscape with binomial noise."""

import numpy as np
import pytest

from vantage.landscapes.replay import best_so_far as replay_best_so_far
from vantage.landscapes.synthetic import LANDSCAPES
from vantage.optim.strategies import StrategyConfig, preset_config

TRIALS = 50


SMOOTH = LANDSCAPES["smooth"]  # one smooth broad optimum (0.80 at h = 35°, v = 12°) on a 0.15 floor


def best_so_far(config: StrategyConfig, budget: int, seed: int) -> list[float]:
    """True success of the best-observed view after each evaluation (Binomial(TRIALS, f) outcomes)."""
    return replay_best_so_far(SMOOTH, config, budget, TRIALS, seed)


@pytest.mark.slow
@pytest.mark.e2e  # 10 s or more: make test-e2e and CI run it, make test leaves it out
def test_vantage_finds_a_near_optimal_view_and_beats_random_search():
    seeds = range(10)
    vantage = [best_so_far(preset_config("vantage", seed=s), 24, s) for s in seeds]
    random = [best_so_far(StrategyConfig(strategy="random", seed=s, q=4), 24, s) for s in seeds]
    hits = sum(curve[-1] >= SMOOTH.optimum - 0.05 for curve in vantage)
    assert hits >= 8, [round(c[-1], 3) for c in vantage]
    assert np.median([c[15] for c in vantage]) > np.median([c[15] for c in random])
