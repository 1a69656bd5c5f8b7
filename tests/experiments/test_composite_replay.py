"""Per-view landscapes (synthetic and recorded) and the replay that scores each strategy's final selection."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "experiments" / "_shared"))
sys.path.insert(0, str(ROOT / "experiments" / "composite_replay"))

from per_view_landscapes import MODELS, PerViewLandscape, RecordedPerViewLandscape, synthetic_landscapes  # noqa: E402

from composite_replay import fine_tunes_to_reach, replay  # noqa: E402
from vantage.errors import VantageError  # noqa: E402
from vantage.viewpoints import Viewpoint  # noqa: E402

VIEWS = [Viewpoint(0, 0), Viewpoint(60, 20), Viewpoint(-60, -20)]


def test_a_fine_tune_helps_the_views_near_its_own():
    land = PerViewLandscape("narrow", MODELS["narrow"], VIEWS, rollouts=4)
    rates = land.rates(np.array([[60.0, 20.0], [-60.0, -20.0]]))
    assert rates[0, 1] > rates[1, 1] + 0.3 and rates[1, 2] > rates[0, 2] + 0.2  # near its own view: better
    assert np.all((rates >= 0) & (rates <= 1))
    flat = PerViewLandscape("flat", MODELS["flat"], VIEWS, rollouts=4)
    spread = flat.objective_at(np.array([[-90.0, -45.0], [90.0, 45.0], [0.0, 0.0]]))
    assert spread.max() - spread.min() < 0.05  # fine-tunes barely matter there
    assert land.optimum >= land.objective_at(np.array([[60.0, 20.0], [0.0, 0.0]])).max() - 1e-3


def test_draws_are_counts_and_seeded():
    land = synthetic_landscapes(rollouts=4)["medium"]
    first = land.draw(Viewpoint(-45, -15), np.random.default_rng(3))
    assert first == land.draw(Viewpoint(-45, -15), np.random.default_rng(3))
    assert [phi for phi, _, _ in first] == land.objective and all(0 <= s <= n == 4 for _, s, n in first)


def test_brief_replay_is_seeded_and_scores_true_values():
    land = synthetic_landscapes(rollouts=4)["broad"]
    first = replay(land, ["vantage-composite", "random"], seeds=1, budget=8, q=4)
    assert _without_seconds(first) == _without_seconds(replay(land, ["vantage-composite", "random"], 1, 8, 4))
    for stats in first["arms"].values():
        assert len(stats["curves"][0]) == 2  # one score per batch of 4
        assert all(0 < x <= land.optimum + 1e-9 for x in stats["curves"][0])
        assert stats["reach_95"][0] in (4, 8, 9)


def _without_seconds(result: dict) -> dict:
    return {arm: {k: v for k, v in stats.items() if k != "seconds"} for arm, stats in result["arms"].items()}


def test_reach_is_counted_in_fine_tunes():
    assert fine_tunes_to_reach([0.1, 0.5, 0.9], 0.9, q=4, budget=12) == 12
    assert fine_tunes_to_reach([0.95, 0.5], 0.9, q=4, budget=8) == 4
    assert fine_tunes_to_reach([0.1, 0.2], 0.9, q=4, budget=8) == 9  # never: more than the budget


def _record(view, counts):
    per_view = [{"view": v.as_list(), "successes": s, "trials": 4} for v, s in zip(VIEWS, counts, strict=True)]
    return {"view": view, "successes": sum(counts), "trials": 12, "per_view": per_view}


def test_recorded_landscape_of_format_2(tmp_path):
    path = tmp_path / "rec.json"
    records = [_record([0, 0], [4, 0, 1]), _record([60, 20], [2, 4, 0]), _record([-60, -20], [1, 0, 3])]
    path.write_text(json.dumps({"format": "vantage-landscape", "version": 2, "views": records}))
    land = RecordedPerViewLandscape.load(path, rollouts=4)
    assert land.true(Viewpoint(60, 20)) == pytest.approx(0.5) and land.optimum == pytest.approx(0.5)
    out = replay(land, ["grid", "vantage-scalar"], seeds=1, budget=3, q=3)
    for stats in out["arms"].values():  # every mount asked once: the selection is one of them
        assert stats["curves"][0][0] in {round(land.true(v), 4) for v in land.mounts}
    v1 = tmp_path / "v1.json"
    v1.write_text(json.dumps({"format": "vantage-landscape", "version": 1,
                              "views": [{"view": [0, 0], "successes": 1, "trials": 2}]}))  # fmt: skip
    with pytest.raises(VantageError, match="needs a landscape of format 2"):
        RecordedPerViewLandscape.load(v1, rollouts=4)


LANDSCAPES = ROOT / "landscapes"
#: every recorded landscape of format 2 in the repository (a task's, once its landscape is whole)
RECORDED_V2 = sorted(
    path
    for path in LANDSCAPES.glob("*.json")
    if not path.name.endswith(".partial.json") and json.loads(path.read_text()).get("version") == 2
)


def test_the_lift_landscape_is_among_the_recorded_ones():
    assert LANDSCAPES / "lift_bc_cpu_v2.json" in RECORDED_V2


@pytest.mark.parametrize("path", RECORDED_V2, ids=lambda path: path.stem)
def test_a_recorded_landscape_is_whole_and_replays_per_view(path):
    """Every candidate mount of its task's config, each with 4 rollouts at each of its 26 objective views;
    a brief replay."""
    data = json.loads(path.read_text())
    assert data["format"] == "vantage-landscape" and data["task"] in {"Lift", "PickPlaceCan", "NutAssemblySquare"}
    mounts = {tuple(r["view"]) for r in data["views"]}
    assert len(mounts) == len(data["views"]) == 21
    objective = {tuple(v) for v in data["objective"]["views"]}
    for record in data["views"]:
        assert {tuple(c["view"]) for c in record["per_view"]} == objective and len(objective) == 26
        assert all(c["trials"] == 4 and 0 <= c["successes"] <= 4 for c in record["per_view"])
        assert record["successes"] == sum(c["successes"] for c in record["per_view"])
    land = RecordedPerViewLandscape.load(path, rollouts=4)
    out = replay(land, ["vantage-composite", "grid"], seeds=1, budget=4, q=4)
    truths = {round(land.true(v), 4) for v in land.mounts}
    for stats in out["arms"].values():  # the selection after one batch is one of the recorded mounts
        assert stats["curves"][0][0] in truths
