"""The default-view check's statistics: Newcombe's interval for a difference of two proportions."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "experiments" / "default_view"))

from default_view import markdown_table, newcombe_difference, row  # noqa: E402


def test_newcombes_worked_example() -> None:
    """Newcombe (1998), Table II, example (a): 56/70 against 48/80 gives 0.2000 [0.0524, 0.3339]."""
    d, low, high = newcombe_difference(56, 70, 48, 80)
    assert d == pytest.approx(0.2)
    assert (low, high) == (pytest.approx(0.0524, abs=5e-4), pytest.approx(0.3339, abs=5e-4))


def test_a_selection_is_compared_with_pi0_and_pi0_is_not() -> None:
    base = {"successes": 40, "trials": 50}
    rows = [row("base", base, base), row("cover2", {"successes": 35, "trials": 50}, base)]
    assert "minus_base" not in rows[0]
    cover = rows[1]
    assert cover["minus_base"] == pytest.approx(-0.1) and cover["minus_base_low"] < -0.1 < cover["minus_base_high"]
    table = markdown_table(rows)
    assert "| cover2 | 35/50 = 70% |" in table and "-10.0 [" in table
