"""The one ask/tell loop of every replay, and replays of named strategies on a recorded landscape."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vantage.errors import SettingError
from vantage.landscapes.recorded import RecordedLandscape
from vantage.landscapes.replay import (
    arm_config,
    ask_and_tell,
    best_so_far,
    evaluations_to_reach,
    median_reach,
    replay_arms,
)
from vantage.landscapes.synthetic import LANDSCAPES
from vantage.optim.strategies import Strategy, StrategyConfig, make_strategy
from vantage.viewpoints import Viewpoint

ROOT = Path(__file__).resolve().parents[2]
LIFT = RecordedLandscape.load(ROOT / "landscapes" / "lift_bc_cpu.json")


def test_ask_and_tell_tells_every_view_once_in_batches_up_to_the_budget() -> None:
    strategy = make_strategy(StrategyConfig(strategy="random", seed=0, q=3))
    asked = []
    told = list(ask_and_tell(strategy, lambda view: (asked.append(view) or 1, 2, ()), budget=7, q=3))
    assert [view for view, _ in told] == asked == [o.view for o in strategy.observations]
    assert [closes for _, closes in told] == [False, False, True, False, False, True, True]  # 3 + 3 + 1
    assert not strategy.pending and all((o.successes, o.trials) == (1, 2) for o in strategy.observations)


class ThreeViews(Strategy):
    """Suggests three fixed views, then none."""

    def _propose(self, q: int, seed: int) -> list[Viewpoint]:
        views = [Viewpoint(0, 0), Viewpoint(30, 0), Viewpoint(60, 0)]
        return views[self.n_suggested : self.n_suggested + q]


def test_a_strategy_that_runs_out_ends_the_replay_early() -> None:
    strategy = ThreeViews(StrategyConfig(strategy="random", q=2))
    told = list(ask_and_tell(strategy, lambda view: (0, 1, ()), budget=50, q=2))
    assert [v for v, _ in told] == [Viewpoint(0, 0), Viewpoint(30, 0), Viewpoint(60, 0)]


def test_best_so_far_keeps_the_best_observed_views_true_rate() -> None:
    smooth = LANDSCAPES["smooth"]
    config = StrategyConfig(strategy="random", seed=3, q=2)
    curve = best_so_far(smooth, config, 8, 20, seed=1)
    assert curve == best_so_far(smooth, config, 8, 20, seed=1) and len(curve) == 8
    expected, best = [], -1.0
    for o in _replayed(smooth, config, 8, 20, seed=1):  # the same draws: a later tie keeps the earlier view
        if o.successes / o.trials > best:
            best, true = o.successes / o.trials, smooth(o.view.h, o.view.v)
        expected.append(true)
    assert curve == expected


def _replayed(surface, config, budget, trials, seed):
    from vantage.landscapes.replay import binomial_answer

    strategy = make_strategy(config)
    list(ask_and_tell(strategy, binomial_answer(surface, trials, np.random.default_rng([seed, 7])), budget, config.q))
    return strategy.observations


def test_a_replay_is_seeded_and_scores_recorded_rates() -> None:
    first = replay_arms(LIFT, LIFT.optimum, LIFT.trials, ["vantage", "random"], seeds=2, budget=6, q=3)
    assert first == replay_arms(LIFT, LIFT.optimum, LIFT.trials, ["vantage", "random"], seeds=2, budget=6, q=3)
    for stats in first["arms"].values():
        assert len(stats["median"]) == 6
        assert all(a <= b + 1e-12 for a, b in zip(stats["q25"], stats["q75"], strict=True))
    one = replay_arms(LIFT, LIFT.optimum, LIFT.trials, ["vantage", "random"], seeds=1, budget=6, q=3)
    recorded = set(np.round(LIFT.rates, 4))  # the curves are stored to 4 decimals
    for stats in one["arms"].values():  # one seed: each score is the recorded rate of an asked view
        assert set(np.round(stats["median"], 4)) <= recorded


def test_a_replay_over_the_mounts_asks_only_recorded_views() -> None:
    out = replay_arms(LIFT, LIFT.optimum, LIFT.trials, ["vantage", "random", "grid"], seeds=1, budget=len(LIFT.views),
                      q=4, mounts=LIFT.views)  # fmt: skip
    assert out["mounts"] is True
    for stats in out["arms"].values():  # every recorded view is asked once: the score ends at one of the two best
        assert stats["median"][-1] >= sorted(LIFT.rates)[-2] - 1e-4
    config = arm_config("vantage", 0, 8, 4, LIFT.views)
    assert {tuple(c) for c in config.candidates} == {(v.h, v.v) for v in LIFT.views}


def test_an_unknown_arm_is_named_with_the_choices() -> None:
    with pytest.raises(SettingError, match="arms = nope: not a replay arm: choose from vantage, vantage-paper"):
        replay_arms(LIFT, LIFT.optimum, LIFT.trials, ["vantage", "nope"], seeds=1, budget=2, q=1)


def test_reach_counts_and_misses() -> None:
    curves = np.array([[0.1, 0.5, 0.9], [0.1, 0.2, 0.3]])
    reach = evaluations_to_reach(curves, 0.9)
    assert reach == [3, None]
    assert median_reach(reach, 3) == "> 3" and median_reach([1, 2, 3], 3) == "2"


def test_allocations_replayed_on_a_landscape_pair_with_fixed_and_spend_what_they_say() -> None:
    from vantage.landscapes.allocation import per_view_rates, replay_allocations

    rates, rollouts = per_view_rates(ROOT / "landscapes" / "lift_bc_cpu_v2.json")
    assert rates.shape == (21, 26) and rollouts == 4
    out = replay_allocations(rates, rollouts, ["halving", "fixed-half"], replays=20, columns=5)
    assert out == replay_allocations(rates, rollouts, ["halving", "fixed-half"], replays=20, columns=5)
    fixed, halving, half = (out["arms"][a] for a in ("fixed", "halving", "fixed-half"))
    assert fixed["rollouts"] == 5 * 4 * 26 and half["rollouts"] == 5 * 2 * 26
    assert halving["rollouts"] == 26 * (5 + 3 + 2)  # 5 columns, then 3, then 2
    assert fixed["found_best_minus_fixed"] is None and fixed["agrees_with_fixed"] == 1.0
    diff = halving["found_best_minus_fixed"]
    assert diff["mean"] == pytest.approx(halving["found_best"] - fixed["found_best"]) and diff["clusters"] == 20
    every = replay_allocations(rates, rollouts, ["halving-2x-keep0.45"], replays=2)
    assert every["arms"]["halving-2x-keep0.45"]["rollouts"] == 26 * (21 + 10 + 5 + 3 + 2)  # under half of fixed's
    assert every["arms"]["halving-2x-keep0.45"]["rollouts_share"] < 0.5
    with pytest.raises(SettingError, match="columns = 30: give 2 to 21"):
        replay_allocations(rates, rollouts, ["halving"], replays=20, columns=30)
