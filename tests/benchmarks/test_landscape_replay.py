"""The recorded Lift landscape (benchmarks/landscapes/) replays offline: nearest-view answers, seeded."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))

from landscape_replay import (  # noqa: E402
    RecordedLandscape,
    arm_config,
    evaluations_to_reach,
    median_reach,
    replay,
)
from vantage.errors import VantageError  # noqa: E402

LANDSCAPE = ROOT / "benchmarks" / "landscapes" / "lift_bc_cpu.json"


def test_recorded_landscape_file_is_complete() -> None:
    data = json.loads(LANDSCAPE.read_text())
    assert data["format"] == "vantage-landscape" and data["task"] == "Lift"
    views = {tuple(r["view"]) for r in data["views"]}
    assert len(views) == len(data["views"]) >= 15  # at least a 5 x 3 grid, no repeats
    assert all(0 <= r["successes"] <= r["trials"] for r in data["views"])
    assert len({round(r["successes"] / r["trials"], 6) for r in data["views"]}) > 1, "a flat landscape"


def test_nearest_recorded_view_answers() -> None:
    land = RecordedLandscape.load(LANDSCAPE)
    for view, rate in zip(land.views, land.rates, strict=True):
        assert land(view.h, view.v) == rate
        assert land(min(90, view.h + 1.0), view.v) == rate  # one degree off still maps to it
    assert land.optimum == max(land.rates)


def test_brief_replay_is_seeded_and_scores_recorded_rates() -> None:
    land = RecordedLandscape.load(LANDSCAPE)
    first = replay(land, ["vantage", "random"], seeds=2, budget=6, q=3)
    again = replay(land, ["vantage", "random"], seeds=2, budget=6, q=3)
    assert first == again
    for stats in first["arms"].values():
        assert len(stats["median"]) == 6
        assert all(a <= b + 1e-12 for a, b in zip(stats["q25"], stats["q75"], strict=True))
    one = replay(land, ["vantage", "random"], seeds=1, budget=6, q=3)
    recorded = set(np.round(land.rates, 4))  # the curves are stored to 4 decimals
    for stats in one["arms"].values():  # one seed: each score is the recorded rate of an asked view
        assert set(np.round(stats["median"], 4)) <= recorded


def test_replay_over_the_mounts_asks_only_recorded_views_without_repeats() -> None:
    land = RecordedLandscape.load(LANDSCAPE)
    out = replay(land, ["vantage", "random", "grid"], seeds=1, budget=len(land.views), q=4, mounts=True)
    assert out["mounts"] is True
    for stats in out["arms"].values():
        # every recorded view is asked once, so the score ends at one of the two best views
        assert stats["median"][-1] >= sorted(land.rates)[-2] - 1e-4  # curves are stored to 4 decimals
    config = arm_config("vantage", 0, 8, 4, land.views)
    assert {tuple(c) for c in config.candidates} == {(v.h, v.v) for v in land.views}


def test_reach_counts_and_misses() -> None:
    curves = np.array([[0.1, 0.5, 0.9], [0.1, 0.2, 0.3]])
    reach = evaluations_to_reach(curves, 0.9)
    assert reach == [3, None]
    assert median_reach(reach, 3) == "> 3"
    assert median_reach([1, 2, 3], 3) == "2"


def test_not_a_landscape(tmp_path: Path) -> None:
    path = tmp_path / "x.json"
    path.write_text(json.dumps({"format": "vantage-run"}))
    with pytest.raises(VantageError, match="not a landscape"):
        RecordedLandscape.load(path)
