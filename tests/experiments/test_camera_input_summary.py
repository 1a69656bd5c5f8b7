"""The camera-input summary: aware minus blind paired within a seed, t over seeds, and the targets."""

from __future__ import annotations

import pytest

from experiment_scripts import load_script

camera_summary = load_script("camera_input", "summarize")


def count(successes: int, trials: int = 100) -> dict:
    return {"successes": successes, "trials": trials, "mean": successes / trials}


def cell(views: int, noise5: int, randomized: int, vs_base: dict | None = None) -> dict:
    final = {"views": count(views), "dynamic": count(10, 24), "default": count(30, 50), "vs_base": vs_base}
    return {"final": final, "noise": {"5": count(noise5)}, "randomized_scenery": count(randomized)}


def record(family: str, seed: int, blind: int, aware: int) -> dict:
    within = {"views": {"mean": (aware - blind) / 100, "low": 0.01, "high": 0.2, "clusters": 100}}
    arms = {"views4": {"none": cell(blind, blind - 10, blind - 20),
                       "plucker": cell(aware, aware - 2, aware - 5, within)}}  # fmt: skip
    return {"family": family, "seed": seed, "arms": arms}


def test_aware_minus_blind_is_paired_per_seed_and_taken_over_seeds():
    summary = camera_summary.summarize([record("act", 0, 50, 62), record("act", 1, 40, 56), record("bc", 0, 20, 25)])
    act = summary["families"]["act"]
    assert act["seeds"] == [0, 1]
    views = act["arms"]["views4"]["plucker"]["views"]
    assert views["mean"] == pytest.approx(0.59)
    assert views["minus_blind"]["mean"] == pytest.approx(0.14) and views["minus_blind"]["clusters"] == 2
    # the calibration sweep and randomized scenery: differences over seeds as well (+20/+24 and +27/+31 points)
    assert act["arms"]["views4"]["plucker"]["noise_5"]["minus_blind"]["mean"] == pytest.approx(0.22)
    assert act["arms"]["views4"]["plucker"]["randomized"]["minus_blind"]["mean"] == pytest.approx(0.29)
    assert "minus_blind" not in act["arms"]["views4"]["none"]["views"]
    one = summary["families"]["bc"]["arms"]["views4"]["plucker"]["views"]["minus_blind"]
    assert one["low"] == 0.01 and one["clusters"] == 100  # one seed: its rollouts' paired interval
    targets = summary["targets"]
    assert targets["act"]["largest_gain"]["camera"] == "plucker" and targets["act"]["best_arm"]["met"] is False
    assert targets["bc"]["largest_gain"]["met"] is False  # +5 points is short of 10
    table = camera_summary.markdown(summary)
    assert "| views4 | plucker | 59.0% |" in table and "+14.0 [" in table


def test_a_gain_meets_the_target_only_with_its_interval_above_zero():
    strong = camera_summary.summarize([record("act", s, 40, 60 + s) for s in range(3)])
    assert strong["targets"]["act"]["largest_gain"]["met"] is True
    noisy = camera_summary.summarize([record("act", 0, 40, 80), record("act", 1, 60, 52)])  # +40, −8
    gain = noisy["targets"]["act"]["largest_gain"]
    assert gain["mean"] == pytest.approx(0.16) and gain["low"] < 0 and gain["met"] is False


def test_an_arm_whose_policy_ignores_its_image_is_void_and_left_out():
    dead = record("bc", 0, 54, 37)
    dead["arms"]["views4"]["none"]["reliance"] = {"agentview_image": 0.0}
    dead["arms"]["views4"]["plucker"]["reliance"] = {"agentview_image": 0.4, "camera_pose": 0.0}
    live = record("bc", 1, 40, 50)
    live["arms"]["views4"]["plucker"]["reliance"] = {"agentview_image": 0.3, "camera_pose": 0.0}  # camera unused
    summary = camera_summary.summarize([dead, live])
    assert summary["void"] == [{"family": "bc", "seed": 0, "arm": "views4", "dead": ["none"]}]
    views = summary["families"]["bc"]["arms"]["views4"]["plucker"]["views"]
    assert views["per_seed"].keys() == {1} and views["mean"] == pytest.approx(0.5)  # seed 1's only
    assert "void: bc seed 0 views4: image encoder dead (camera-none:" in camera_summary.markdown(summary)


def test_records_of_one_family_and_seed_at_other_training_settings_are_summarized_apart():
    preset, slower = record("bc", 0, 54, 37), {**record("bc", 0, 29, 40), "overrides": {"learning_rate": 1e-4}}
    summary = camera_summary.summarize([{**preset, "overrides": {}}, slower])
    assert set(summary["families"]) == {"bc", "bc (learning_rate 0.0001)"}
    assert summary["families"]["bc (learning_rate 0.0001)"]["arms"]["views4"]["none"]["views"]["mean"] == 0.29
    assert summary["families"]["bc"]["arms"]["views4"]["none"]["views"]["mean"] == 0.54
    older = camera_summary.summarize([record("bc", 0, 54, 37)])  # no overrides kept, no config file: the family
    assert set(older["families"]) == {"bc"}


def test_a_later_arms_blind_policy_is_compared_with_the_first_arms_over_seeds():
    def two_arms(seed: int, first: int, later: int) -> dict:
        out = record("bc", seed, first, first + 1)
        out["arms"]["uniform_200x1"] = record("bc", seed, later, later - 7)["arms"]["views4"]
        out["arms"]["uniform_200x1"]["none"]["vs_first_arm"] = {"views": {"mean": 0.22, "low": 0.1, "high": 0.34}}
        return out

    one = camera_summary.summarize([two_arms(0, 29, 52)])["families"]["bc"]["arms"]
    assert one["uniform_200x1"]["none"]["views"]["minus_first_arm"]["low"] == 0.1  # one seed: the recorded pairing
    assert "minus_first_arm" not in one["views4"]["none"]["views"]  # the first arm has nothing to differ from
    assert "minus_first_arm" not in one["uniform_200x1"]["plucker"]["views"]
    over = camera_summary.summarize([two_arms(0, 29, 52), two_arms(1, 30, 47)])["families"]["bc"]["arms"]
    data = over["uniform_200x1"]["none"]["views"]["minus_first_arm"]
    assert data["mean"] == pytest.approx(0.20) and data["clusters"] == 2  # +23 and +17 points, t over the seeds
    void = two_arms(0, 29, 52)
    void["arms"]["views4"]["none"]["reliance"] = {"agentview_image": 0.0}  # the first arm void: nothing to pair
    left = camera_summary.summarize([void])["families"]["bc"]["arms"]
    assert "minus_first_arm" not in left["uniform_200x1"]["none"]["views"]
    assert "+22.0 [+10.0, +34.0]" in camera_summary.markdown(camera_summary.summarize([two_arms(0, 29, 52)]))
