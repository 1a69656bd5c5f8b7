"""Sample efficiency: vantage against random and grid search on a smooth 2-D success landscape with binomial noise."""

import math

import numpy as np
import pytest

from vantage.optim.strategies import StrategyConfig, make_strategy, preset_config

TRIALS = 50


def smooth(h: float, v: float) -> float:
    """One smooth broad optimum (0.80 at h = 35°, v = 12°) on a 0.15 floor."""
    return 0.15 + 0.65 * math.exp(-0.5 * (((h - 35.0) / 40.0) ** 2 + ((v - 12.0) / 22.0) ** 2))


OPTIMUM = 0.80


def best_so_far(config: StrategyConfig, budget: int, seed: int) -> list[float]:
    """True success of the best-observed view after each evaluation (Binomial(TRIALS, f) outcomes)."""
    strategy = make_strategy(config)
    rng = np.random.default_rng([seed, 7])
    curve, best_rate, best_true = [], -1.0, 0.0
    while len(curve) < budget:
        for view in strategy.ask(min(config.q, budget - len(curve))):
            p = smooth(view.h, view.v)
            s = int(rng.binomial(TRIALS, p))
            strategy.tell(view, s, TRIALS)
            if s / TRIALS > best_rate:
                best_rate, best_true = s / TRIALS, p
            curve.append(best_true)
    return curve


@pytest.mark.slow
def test_vantage_finds_a_near_optimal_view_and_beats_random_search():
    seeds = range(10)
    vantage = [best_so_far(preset_config("vantage", seed=s), 24, s) for s in seeds]
    random = [best_so_far(StrategyConfig(strategy="random", seed=s, q=4), 24, s) for s in seeds]
    hits = sum(curve[-1] >= OPTIMUM - 0.05 for curve in vantage)
    assert hits >= 8, [round(c[-1], 3) for c in vantage]
    assert np.median([c[15] for c in vantage]) > np.median([c[15] for c in random])
