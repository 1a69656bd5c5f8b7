"""Successive halving among a final evaluation's columns, against today's fixed rollouts."""

from __future__ import annotations

import numpy as np
import pytest

from vantage.evaluation.allocation import binomial_draw, fixed_allocation, successive_halving


def constant_draw(rates: list[float]):
    """Column c succeeds on every pull when its rate is 1 and never when 0 (no noise: the rule shows)."""
    return lambda column, start, stop: np.full(stop - start, rates[column])


def test_halving_keeps_the_better_half_each_sweep_and_picks_the_last_one_left() -> None:
    rates = [0.0, 1.0, 0.0, 1.0, 0.0]
    result = successive_halving(5, views=3, draw=constant_draw(rates), max_sweeps=4)
    assert result.rounds == ((1, 3, 0), (1, 3), (1,))  # ceil(5/2) = 3, then 2, then 1; ties: the earlier
    assert result.pick == 1 and result.pulls == (6, 9, 3, 9, 3) and result.rollouts == 30
    assert result.successes == (0, 9, 0, 9, 0)


def test_a_smaller_keep_share_drops_more_each_round_and_spends_under_half_of_fixed() -> None:
    rates = [0.0] * 20 + [1.0]  # the last column is the best
    result = successive_halving(21, views=2, draw=constant_draw(rates), max_sweeps=8, keep=0.45)
    assert [len(kept) for kept in result.rounds] == [10, 5, 3, 2, 1]  # ceil(0.45 n) each round
    assert result.pick == 20 and result.rollouts == 2 * (21 + 10 + 5 + 3 + 2)
    assert result.rollouts <= fixed_allocation(21, 2 * 4, constant_draw(rates)).rollouts / 2  # today's 4 sweeps
    halved = successive_halving(21, views=2, draw=constant_draw(rates), max_sweeps=8)
    assert [len(kept) for kept in halved.rounds] == [11, 6, 3, 2, 1] and halved.rollouts > result.rollouts


def test_halving_stops_at_its_cap_and_picks_the_best_observed_of_the_survivors() -> None:
    result = successive_halving(8, views=2, draw=constant_draw([0, 0, 0, 1, 0, 0, 1, 0]), max_sweeps=2)
    assert len(result.rounds) == 2 and result.rounds[-1] == (3,)
    assert max(result.pulls) == 4 and result.rollouts == 2 * (8 + 4)


def test_fixed_gives_every_column_the_same_rollouts_and_breaks_ties_by_order() -> None:
    result = fixed_allocation(3, 10, constant_draw([1.0, 1.0, 0.0]))
    assert result.pulls == (10, 10, 10) and result.successes == (10, 10, 0) and result.pick == 0


def test_the_draw_is_one_sequence_per_column_that_every_allocation_reads_a_prefix_of() -> None:
    rates = np.array([[0.5, 0.2], [0.9, 0.1]])
    draw = binomial_draw(rates, pulls=40, seed=3)
    whole = draw(1, 0, 40)
    assert np.array_equal(np.concatenate([draw(1, 0, 7), draw(1, 7, 40)]), whole)
    assert np.array_equal(binomial_draw(rates, 40, seed=3)(1, 0, 40), whole)  # seeded
    assert not np.array_equal(binomial_draw(rates, 40, seed=4)(1, 0, 40), whole)
    many = binomial_draw(rates, pulls=40_000, seed=0)
    assert many(1, 0, 40_000)[0::2].mean() == pytest.approx(0.9, abs=0.01)  # even pulls: view 0
    assert many(1, 0, 40_000)[1::2].mean() == pytest.approx(0.1, abs=0.01)


def test_bad_settings_are_refused() -> None:
    with pytest.raises(ValueError, match=r"keep 1\.5"):
        successive_halving(3, 2, constant_draw([0, 0, 0]), max_sweeps=2, keep=1.5)


def test_a_race_drops_only_what_its_intervals_rule_out() -> None:
    from vantage.evaluation.allocation import race

    spread = race(3, views=10, draw=constant_draw([1.0, 0.0, 0.0]), max_sweeps=4)
    assert spread.pick == 0 and spread.pulls == (10, 10, 10) and spread.rounds == ((0,),)
    close = race(2, views=10, draw=constant_draw([1.0, 1.0]), max_sweeps=4)
    assert close.pulls == (40, 40) and close.pick == 0 and len(close.rounds) == 4
