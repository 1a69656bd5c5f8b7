"""The set landscapes (a fine-tune on several views) and the replay of the set strategies on them."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "experiments" / "_shared"))
sys.path.insert(0, str(ROOT / "experiments" / "set_replay"))

from per_view_landscapes import MODELS, lift_objective_views  # noqa: E402

from set_replay import (  # noqa: E402
    MOUNTS,
    CoverArm,
    SetArm,
    SetLandscape,
    greedy_oracle,
    replay,
    run_vantage_cover,
    run_vantage_set,
)
from vantage.viewpoints import Viewpoint  # noqa: E402


def _land(name: str = "medium") -> SetLandscape:
    return SetLandscape(name, MODELS[name], lift_objective_views(), rollouts=4)


def test_more_views_never_hurt_and_each_helps_the_views_near_it():
    land = _land("narrow")
    one, two = [Viewpoint(51.43, 30)], [Viewpoint(51.43, 30), Viewpoint(-51.43, -30)]
    assert land.true([]) < land.true(one) < land.true(two)
    gain = land.rates(two) - land.rates(one)
    assert np.all(gain >= 0)
    near = int(np.argmin([abs(v.h + 45) + abs(v.v + 30) for v in land.objective]))
    far = int(np.argmin([abs(v.h - 90) + abs(v.v - 30) for v in land.objective]))
    assert gain[near] > gain[far] + 0.1


def test_the_greedy_oracle_bounds_one_fine_tune_arms_and_the_replay_is_whole():
    land = _land()
    oracle = land.true(greedy_oracle(land, 2))
    small = SetArm(rounds=1, n_init=2, q=2)
    arms = {"vantage_set": small, "vantage_set, previous": SetArm(rounds=1, n_init=2, q=2, stage_start="previous")}
    result = replay(land, 2, seeds=2, arms=arms, covers={"cover:max": CoverArm()})
    assert result["oracle"] == round(oracle, 4)
    assert set(result["scores"]) == {*arms, "cover:max", "vr", "grid_set"}
    assert all(len(v) == 2 for v in result["scores"].values())
    assert result["finetunes"]["cover:max"] == 4 + 1  # one search of a stage's budget, then the set's fine-tune
    assert set(result["cover_vs"]["cover:max"]) == {"vr", "grid_set"}
    assert max(max(v) for v in result["scores"].values()) <= oracle + 1e-9
    assert result["finetunes"]["vantage_set"] == 2 * 4
    paired = result["vs_headline"]["vantage_set, previous"]
    assert paired["better"] + paired["worse"] <= 2
    views = run_vantage_set(land, 2, seed=0, arm=small)
    assert len(views) == 2 and len(set(views)) == 2 and set(views) <= set(MOUNTS)
    assert views == run_vantage_set(land, 2, seed=0, arm=small)  # seeded


def test_a_cover_study_ends_with_k_distinct_searched_mounts():
    land = _land("broad")
    views = run_vantage_cover(land, 3, seed=1, arm=CoverArm(coverage="noisy_or"), budget=6)
    assert len(views) == 3 and len(set(views)) == 3 and set(views) <= set(MOUNTS)
    assert views == run_vantage_cover(land, 3, seed=1, arm=CoverArm(coverage="noisy_or"), budget=6)
