"""The landscape file: what its fingerprint follows, how it is read, and the nearest-view surface."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from vantage.errors import VantageError
from vantage.landscapes.recorded import RecordedLandscape, landscape_fingerprint, landscape_table, read_landscape
from vantage.pipeline.config import config_from_dict, load_config
from vantage.pipeline.recorded import RecordedAnswers
from vantage.viewpoints import Viewpoint

ROOT = Path(__file__).resolve().parents[2]
LIFT_V1 = ROOT / "landscapes" / "lift_bc_cpu.json"
LIFT_V2 = ROOT / "landscapes" / "lift_bc_cpu_v2.json"


def test_the_fingerprint_follows_what_the_counts_depend_on() -> None:
    base = {"evaluation": {"views": "0,0;30,0", "rollouts": 2}}
    plain = landscape_fingerprint(config_from_dict(base))
    spread = {**base, "execution": {"workers": 1}, "name": "other", "study": {"n_init": 3}}
    assert landscape_fingerprint(config_from_dict(spread)) == plain  # how work is spread changes no count
    for changes in (
        {"evaluation": {"views": "0,0;30,0", "rollouts": 3}},
        {"finetune": {"epochs": 1}},
        {"render_profile": "full"},
        {"demos": {"episodes": 7}},
        {"seed": 1},
    ):
        assert landscape_fingerprint(config_from_dict({**base, **changes})) != plain, changes


def test_a_given_pi0_counts_by_its_weights_not_its_folder(tmp_path) -> None:
    cfg = load_config(ROOT / "configs/lift_cpu_table1.yaml")
    copy = tmp_path / "elsewhere"
    shutil.copytree(ROOT / cfg.policy.checkpoint, copy)
    at = lambda path: cfg.model_copy(update={"policy": cfg.policy.model_copy(update={"checkpoint": str(path)})})  # noqa: E731
    assert landscape_fingerprint(at(ROOT / cfg.policy.checkpoint)) == landscape_fingerprint(at(copy))


def test_the_shipped_landscape_answers_the_lift_configs_searches() -> None:
    """Its fingerprint is still the Lift table's and the K-view config's (a setting that changes what a
    fine-tune or evaluation does must change it): `study.recorded` takes its counts for them."""
    for config in ("configs/lift_cpu_table1.yaml", "configs/lift_cpu_sets.yaml"):
        cfg = load_config(ROOT / config)
        answers = RecordedAnswers.load(LIFT_V2, cfg)
        mounts = [Viewpoint(h, v) for h, v in cfg.study.optimizer["candidates"]]
        assert all(answers.answer((m,)) is not None for m in mounts)
        assert answers.answer((Viewpoint(51.43, 30),))["successes"] == 24


def test_every_shipped_landscape_is_whole_and_not_flat() -> None:
    for path in sorted((ROOT / "landscapes").glob("*.json")):
        data = read_landscape(path)
        views = {tuple(r["view"]) for r in data["views"]}
        assert len(views) == len(data["views"]) >= 15, path.name  # at least a 5 × 3 grid, no repeats
        assert all(0 <= r["successes"] <= r["trials"] for r in data["views"]), path.name
        assert len({round(r["successes"] / r["trials"], 6) for r in data["views"]}) > 1, f"{path.name} is flat"


def test_a_file_that_is_not_a_per_view_landscape_is_refused_with_the_way_to_make_one(tmp_path) -> None:
    other = tmp_path / "x.json"
    other.write_text(json.dumps({"format": "vantage-run"}))
    with pytest.raises(VantageError, match=r"not a landscape file .*vantage landscape record"):
        read_landscape(other)
    with pytest.raises(VantageError, match="version 1 landscape has no per-view counts"):
        read_landscape(LIFT_V1, min_version=2)
    broken = tmp_path / "broken.json"
    broken.write_text("{")
    with pytest.raises(VantageError, match="cannot read it"):
        RecordedLandscape.load(broken)
    cfg = load_config(ROOT / "configs/lift_cpu_table1.yaml")
    with pytest.raises(VantageError, match=r"^study.recorded .*version 1 landscape"):
        RecordedAnswers.load(LIFT_V1, cfg)


def test_the_nearest_recorded_view_answers_over_theta() -> None:
    land = RecordedLandscape.load(LIFT_V1)
    for view, rate in zip(land.views, land.rates, strict=True):
        assert land(view.h, view.v) == rate
        assert land(min(90, view.h + 1.0), view.v) == rate  # one degree off still maps to it
    assert land.optimum == max(land.rates) and land.trials == min(r["trials"] for r in read_landscape(LIFT_V1)["views"])


def test_the_table_puts_each_count_at_its_row_and_column() -> None:
    records = [{"view": [0.0, 0.0], "successes": 3, "trials": 4}, {"view": [45.0, 30.0], "successes": 1, "trials": 4}]
    rows = landscape_table(records).splitlines()
    assert rows[0] == "| v \\ h | 0 | 45 |"
    assert rows[2] == "| 0 | 3/4 |  |" and rows[3] == "| 30 |  | 1/4 |"
