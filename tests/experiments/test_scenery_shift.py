"""The scenery shift's summary: each scenery's counts and the difference paired rollout by rollout."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "experiments" / "scenery_shift"))

from scenery_shift import summary  # noqa: E402


def evaluation(outcomes: list[bool]) -> dict:
    return {"views": {"rollouts": [{"camera": 0, "rollout": i, "success": s} for i, s in enumerate(outcomes)]}}


def test_the_difference_is_paired_rollout_by_rollout():
    fixed = evaluation([True] * 6 + [False] * 2)
    randomized = evaluation([True, False, True, False, True, True, False, True])  # 0, −1, 0, −1, 0, 0, 0, +1
    result = summary(fixed, randomized)
    assert result["fixed"] == {"successes": 6, "trials": 8} and result["randomized"] == {"successes": 5, "trials": 8}
    paired = result["randomized_minus_fixed"]
    assert paired["mean"] == pytest.approx(-0.125) and paired["clusters"] == 8
    half = 2.364624 * 0.640870 / 8**0.5  # t(0.975, 7) × the differences' sd / √8
    assert paired["low"] == pytest.approx(-0.125 - half, abs=1e-4)
    assert paired["high"] == pytest.approx(-0.125 + half, abs=1e-4)
