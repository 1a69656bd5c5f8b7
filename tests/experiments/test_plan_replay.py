"""The plan search replayed on the synthetic set landscapes: whole plans of K mounts, paired with the other arms."""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "experiments" / "_shared"))
sys.path.insert(0, str(ROOT / "experiments" / "set_replay"))
sys.path.insert(0, str(ROOT / "experiments" / "plan_replay"))

from per_view_landscapes import MODELS, lift_objective_views  # noqa: E402

from plan_replay import markdown, replay, run_plan_search  # noqa: E402
from set_replay import MOUNTS, SetLandscape  # noqa: E402


def test_a_plan_search_ends_on_k_distinct_mounts_and_its_seed_fixes_them():
    land = SetLandscape("medium", MODELS["medium"], lift_objective_views(), rollouts=4)
    plan = run_plan_search(land, 3, seed=0, n_init=3, rounds=1, q=2)
    assert len(set(plan)) == 3 and set(plan) <= set(MOUNTS)
    assert run_plan_search(land, 3, seed=0, n_init=3, rounds=1, q=2) == plan


def test_the_replay_pairs_the_plan_search_with_every_arm_by_seed():
    land = SetLandscape("broad", MODELS["broad"], lift_objective_views(), rollouts=4)
    result = replay(land, 2, seeds=2, n_init=2, rounds=1, q=2)
    for arm, paired in result["plan_search_vs"].items():
        diffs = [a - b for a, b in zip(result["scores"]["plan_search"], result["scores"][arm], strict=True)]
        assert (paired["better"], paired["worse"]) == (sum(d > 0 for d in diffs), sum(d < 0 for d in diffs)), arm
    assert result["finetunes"] == {"plan_search": 4, "vr": 1, "grid_set": 1, "cover:max": 5}
    table = markdown({"seeds": 2, "rollouts": 4, "objective_views": 26, "n_init": 2, "rounds": 1, "q": 2,
                      "replays": [result], "seconds": 1.0}, "cmd")  # fmt: skip
    assert "| broad | 2 |" in table and "plan search" in table
