"""The synthetic landscapes the optimizer is tested on: rates in [0, 1], known optima, a seeded replay."""

import numpy as np
import pytest

from vantage.landscapes.replay import best_so_far
from vantage.landscapes.synthetic import LANDSCAPES
from vantage.optim.strategies import StrategyConfig


@pytest.mark.parametrize("name", sorted(LANDSCAPES))
def test_each_landscape_is_a_rate_over_theta_and_reaches_its_recorded_optimum(name: str) -> None:
    land = LANDSCAPES[name]
    values = np.array([land(h, v) for h in np.linspace(-90, 90, 37) for v in np.linspace(-45, 45, 19)])
    assert values.min() >= 0.0 and values.max() <= land.optimum <= 1.0
    assert values.max() > land.optimum - 0.05  # a coarse 5° grid comes close to the 0.5° one's maximum


def test_the_smooth_landscape_has_its_documented_optimum_and_a_replay_repeats_by_seed() -> None:
    smooth = LANDSCAPES["smooth"]
    assert smooth.optimum == pytest.approx(0.80) and smooth(35.0, 12.0) == pytest.approx(0.80)
    config = StrategyConfig(strategy="random", seed=3, q=2)
    first, again = best_so_far(smooth, config, 6, 20, seed=1), best_so_far(smooth, config, 6, 20, seed=1)
    assert first == again and len(first) == 6 and all(0.15 <= p <= smooth.optimum for p in first)
