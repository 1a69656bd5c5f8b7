"""Table cells: the mean over cameras with a 95% Wilson interval that does not collapse at 0 or 1."""

from __future__ import annotations

import numpy as np
import pytest

from vantage.pipeline.results import cell, final_summary, wilson_interval


@pytest.mark.parametrize("trials", [1, 2, 12, 52])
def test_wilson_interval_is_not_degenerate_at_the_edges(trials: int) -> None:
    low, high = wilson_interval(1.0, trials)
    assert high == 1.0 and low == pytest.approx(trials / (trials + 1.959963984540054**2))
    low, high = wilson_interval(0.0, trials)
    assert low == 0.0 and 0 < high < 1


def test_wilson_interval_covers_at_least_nominally() -> None:
    """Coverage over p for n = 52 (the Lift benchmark's objective size) stays near 95%."""
    rng = np.random.default_rng(0)
    n = 52
    for p in (0.05, 0.25, 0.5, 0.9):
        draws = rng.binomial(n, p, size=4000) / n
        covered = np.mean([lo <= p <= hi for lo, hi in (wilson_interval(d, n) for d in draws)])
        assert covered > 0.92, (p, covered)


def test_wilson_interval_narrows_with_trials_and_contains_the_rate() -> None:
    widths = []
    for n in (4, 16, 64, 256):
        low, high = wilson_interval(0.25, n)
        assert low < 0.25 < high
        widths.append(high - low)
    assert widths == sorted(widths, reverse=True)
    with pytest.raises(ValueError, match="trials"):
        wilson_interval(0.5, 0)


def test_cell_is_the_mean_over_cameras_with_the_pooled_interval() -> None:
    records = [{"successes": 2, "trials": 2}, {"successes": 0, "trials": 2}, {"successes": 1, "trials": 2}]
    out = cell(records)
    assert out.successes == 3 and out.trials == 6
    assert out.mean == pytest.approx(0.5)
    assert (out.low, out.high) == pytest.approx(wilson_interval(0.5, 6))
    assert cell([]) is None
    every = cell([{"successes": 2, "trials": 2}] * 6)  # all paths succeed: still an honest interval
    assert every.mean == 1.0 and every.high == 1.0 and 0.6 < every.low < 0.8


def _records(matrix: list[list[int]], label: str = "v") -> list[dict]:
    """Per-camera evaluation records (with per-rollout outcomes) of a camera × rollout matrix."""
    return [
        {"camera": f"{label}{j}", "view": [15.0 * j, 0.0], "successes": sum(row), "trials": len(row),
         "rollouts": [{"camera": 0, "rollout": i, "success": bool(y)} for i, y in enumerate(row)]}
        for j, row in enumerate(matrix)
    ]  # fmt: skip


def test_a_shared_scene_cell_is_clustered_by_scene_and_says_so() -> None:
    rows = [[1, 1, 0, 0]] * 6  # every view agrees on every scene: 4 draws, not 24
    independent, shared = cell(_records(rows)), cell(_records(rows), "shared")
    assert independent.method == "wilson" and shared.method == "scene-clustered t"
    assert independent.mean == shared.mean == pytest.approx(0.5)
    assert shared.high - shared.low > 2 * (independent.high - independent.low)
    told = cell([{"successes": 2, "trials": 4}], "shared")  # counts without rollouts: Wilson, named so
    assert told.method == "wilson"


def test_a_final_summary_pairs_each_row_with_pi0s() -> None:
    base = (_records([[0] * 10])[0], _records([[0, 0]] * 8), _records([[0, 1]] * 6, "p"))
    mine = (_records([[1] * 10])[0], _records([[1, 1]] * 8), _records([[0, 1]] * 6, "p"))
    summary = final_summary(*mine, scenes="per_view", base=base)
    vs = summary.vs_base
    assert vs.views.mean == pytest.approx(1.0) and vs.views.excludes_zero()
    assert vs.dynamic.mean == 0.0 and not vs.dynamic.excludes_zero()
    assert vs.default.clusters == 10
    assert final_summary(*base).vs_base is None
