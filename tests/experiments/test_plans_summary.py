"""The plans experiment's summary over seeds: paired per seed, interval over seeds."""

from __future__ import annotations

import pytest

from experiment_scripts import load_script

plans_summary = load_script("plans_lift_bc", "summarize")
markdown, summarize = plans_summary.markdown, plans_summary.summarize


def cells(views: int, default: int) -> dict:
    return {"views": {"successes": views, "trials": 100}, "dynamic": {"successes": 5, "trials": 20},
            "default": {"successes": default, "trials": 50}}  # fmt: skip


def test_differences_are_paired_within_seeds_and_averaged_over_them():
    per_seed = {
        0: {"base": cells(5, 30), "vr4": cells(30, 25), "grid4": cells(40, 20)},
        1: {"base": cells(7, 32), "vr4": cells(50, 26), "grid4": cells(54, 22)},
        2: {"base": cells(6, 31), "vr4": cells(40, 24), "grid4": cells(48, 21)},
    }
    summary = summarize(per_seed)
    grid = summary["columns"]["grid4"]["views"]
    assert grid["mean"] == pytest.approx((0.40 + 0.54 + 0.48) / 3)
    minus = grid["minus_vr4"]  # +10, +4, +8 points: mean +7.33, t on 2 d.f.
    assert minus["mean"] == pytest.approx(0.0733, abs=1e-4) and minus["clusters"] == 3
    # sd 3.06 points, se 1.76, t(0.975, 2) = 4.30: half-width 7.6 points, so three seeds this close cannot exclude 0
    assert minus["low"] == pytest.approx(-0.0026, abs=2e-4) and minus["high"] == pytest.approx(0.1492, abs=2e-4)
    assert "minus_vr4" not in summary["columns"]["vr4"]["views"]
    assert summary["columns"]["grid4"]["default"]["minus_base"]["mean"] == pytest.approx(-0.2)
    table = markdown(summary)
    assert "| grid4 | 47.3% | s0: 40/100, s1: 54/100, s2: 48/100 | +7.3 [" in table


def test_a_column_added_after_some_seeds_is_summarized_over_the_seeds_that_ran_it():
    per_seed = {
        0: {"base": cells(5, 30), "vr4": cells(30, 25)},
        1: {"base": cells(7, 32), "vr4": cells(50, 26), "plans4": cells(60, 28)},
        2: {"base": cells(6, 31), "vr4": cells(40, 24), "plans4": cells(46, 27)},
    }
    summary = summarize(per_seed)
    plans = summary["columns"]["plans4"]["views"]
    assert list(plans["per_seed"]) == [1, 2] and plans["mean"] == pytest.approx(0.53)
    assert plans["minus_vr4"]["mean"] == pytest.approx(0.08) and plans["minus_vr4"]["clusters"] == 2
    assert summary["columns"]["vr4"]["views"]["minus_base"]["clusters"] == 3  # the others keep every seed
    assert "| plans4 | 53.0% | s1: 60/100, s2: 46/100 | +8.0 [" in markdown(summary)


def test_each_columns_cpu_minutes_come_from_its_budget_and_are_averaged_over_its_seeds():
    cost_of = plans_summary.cost_of

    results = {"strategies": [{"name": "vr4", "budget": {"cpu_minutes": 100.0}}, {"name": "new", "budget": None}],
               "plans": [{"name": "stair50x4", "cpu_minutes": 30.0}]}  # fmt: skip
    assert cost_of(results) == {"vr4": 100.0, "stair50x4": 30.0}
    per_seed = {0: {"base": cells(5, 30), "vr4": cells(30, 25)}, 1: {"base": cells(7, 32), "vr4": cells(50, 26)}}
    summary = summarize(per_seed, costs={0: {"vr4": 100.0}, 1: {"vr4": 120.0}})
    assert summary["columns"]["vr4"]["cpu_minutes"] == {0: 100.0, 1: 120.0}
    assert "cpu_minutes" not in summary["columns"]["base"]
    assert markdown(summary).splitlines()[3].endswith("| 110 |")


def test_a_seeds_cells_include_its_camera_plan_columns():
    cells_of = plans_summary.cells_of

    def final(views: int) -> dict:
        return {"views": {"successes": views, "trials": 100}, "dynamic": {"successes": 1, "trials": 20},
                "default": {"successes": 30, "trials": 50}}  # fmt: skip

    results = {"base": {"final": final(5)}, "strategies": [{"name": "vr4", "final": final(30)}],
               "plans": [{"name": "stair50x4", "final": final(44)}, {"name": "unfinished", "final": None}]}  # fmt: skip
    cells = cells_of(results)
    assert set(cells) == {"base", "vr4", "stair50x4"} and cells["stair50x4"]["views"]["successes"] == 44
    older = {k: v for k, v in results.items() if k != "plans"}  # results written before plan columns
    assert set(cells_of(older)) == {"base", "vr4"}
    arms = {"base": final(5), "arms": {"uniform_200x1": {"final": final(39)}}}  # the camera_plans experiment's
    assert (
        set(cells_of(arms)) == {"base", "uniform_200x1"} and cells_of(arms)["uniform_200x1"]["views"]["successes"] == 39
    )


def test_the_picture_is_written_whole_as_a_png(tmp_path):
    figure = plans_summary.figure

    per_seed = {0: {"base": cells(5, 30), "vr4": cells(30, 25)}, 1: {"base": cells(7, 32), "vr4": cells(50, 26)}}
    path = figure(summarize(per_seed), tmp_path / "plans.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and not list(tmp_path.glob("*.tmp*"))


def test_a_seeds_added_columns_join_its_own_from_their_results_file(tmp_path):
    cells_of, merged, results_by_seed = plans_summary.cells_of, plans_summary.merged, plans_summary.results_by_seed

    def final(views: int) -> dict:
        return {"views": {"successes": views, "trials": 100}, "dynamic": {"successes": 1, "trials": 20},
                "default": {"successes": 30, "trials": 50}}  # fmt: skip

    import json

    first = {"base": {"final": final(5)}, "strategies": [{"name": "vr4", "final": final(30)}]}
    added = {"base": {"final": final(5)}, "strategies": [{"name": "plans4", "final": final(44)}]}
    (tmp_path / "seed0.json").write_text(json.dumps(first))
    (tmp_path / "seed0_added.json").write_text(json.dumps(added))
    (tmp_path / "seed1.json").write_text(json.dumps(first))
    files = results_by_seed(tmp_path)
    assert list(files) == [0, 1] and len(files[0]) == 2 and files[0][0] == first  # the seed's own file first
    cells = merged(cells_of(r) for r in files[0])
    assert set(cells) == {"base", "vr4", "plans4"} and cells["plans4"]["views"]["successes"] == 44
