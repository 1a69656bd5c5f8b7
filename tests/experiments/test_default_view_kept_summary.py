"""The default-view summary: each variant's loss at the default view against π0, its cost over Θ against the
column's own fine-tune, paired within a seed and Student's t over seeds, and the 5-point target."""

from __future__ import annotations

import pytest

from experiment_scripts import load_script

kept_summary = load_script("default_view_kept", "summarize")


def count(successes: int, trials: int) -> dict:
    return {"successes": successes, "trials": trials, "mean": successes / trials}


def final(default: int, views: int, vs_base: dict | None = None) -> dict:
    return {"default": count(default, 50), "views": count(views, 104), "dynamic": count(10, 24), "vs_base": vs_base}


def record(seed: int, pi0: int, own: int, variant: int, views: int = 40) -> dict:
    within = {"default": {"mean": (variant - pi0) / 50, "low": -0.04, "high": 0.08}}
    cell = {
        "final": final(variant, views, within),
        "vs_column": {"views": {"mean": (views - 44) / 104}, "dynamic": {"mean": 0.0}},
    }
    return {"seed": seed, "column": "uniform_200x1", "base": final(pi0, 6), "own": final(own, 44),
            "variants": {"epochs=1": cell}}  # fmt: skip


def test_a_variants_default_view_loss_is_taken_over_seeds_and_checked_against_five_points():
    summary = kept_summary.summarize([record(0, 27, 22, 26), record(1, 27, 25, 27), record(2, 27, 23, 25)])
    column = summary["columns"]["uniform_200x1"]
    assert column["seeds"] == [0, 1, 2] and column["pi0_default"][0]["successes"] == 27
    own = column["own"]["default_minus_pi0"]
    assert own["mean"] == pytest.approx(-0.0733, abs=1e-4) and own["clusters"] == 3  # −5, −2, −4 of 50
    assert column["own"]["default_target"] == {"holds": False, "shown": False}
    variant = column["variants"]["epochs=1"]
    assert variant["default_minus_pi0"]["mean"] == pytest.approx(-0.02)  # −1, 0, −2 of 50
    assert variant["default_target"]["holds"] is True
    assert variant["views_minus_own"]["mean"] == pytest.approx(-4 / 104)  # what it costs over Θ
    assert variant["dynamic_minus_own"]["mean"] == 0.0  # and under the moving camera (10 of 24 in each)
    assert "`epochs=1` | 26 / 27 / 25 | −2.0" in kept_summary.markdown(summary)


def test_one_seed_keeps_its_rollouts_paired_interval():
    summary = kept_summary.summarize([record(0, 27, 22, 26)])
    loss = summary["columns"]["uniform_200x1"]["variants"]["epochs=1"]["default_minus_pi0"]
    assert loss == {"mean": pytest.approx(-0.02), "low": -0.04, "high": 0.08}
    # its lower end, −4 points, is within the target: shown on this seed's rollouts
    assert summary["columns"]["uniform_200x1"]["variants"]["epochs=1"]["default_target"]["shown"] is True
