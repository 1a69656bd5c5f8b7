"""The landscape recorder's resume across sittings: what a view's counts depend on, and nothing else."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))

from lift_landscape import merged_work, pi0_origin, recorded_so_far, view_record, with_workers  # noqa: E402
from vantage.pipeline.artifacts import RunDir  # noqa: E402
from vantage.pipeline.config import config_from_dict, load_config  # noqa: E402
from vantage.pipeline.recorded import landscape_fingerprint  # noqa: E402
from vantage.viewpoints import Viewpoint  # noqa: E402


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
    import shutil

    cfg = load_config(ROOT / "configs/lift_cpu_table1.yaml")
    shipped = ROOT / cfg.policy.checkpoint
    copy = tmp_path / "elsewhere"
    shutil.copytree(shipped, copy)
    at = lambda path: cfg.model_copy(update={"policy": cfg.policy.model_copy(update={"checkpoint": str(path)})})  # noqa: E731
    assert landscape_fingerprint(at(shipped)) == landscape_fingerprint(at(copy))


def test_an_earlier_sittings_records_are_kept_only_under_the_same_fingerprint(tmp_path) -> None:
    path = tmp_path / "lift.partial.json"
    assert recorded_so_far(path, "abc") == {"fingerprint": "abc", "views": [], "work": []}
    path.write_text(json.dumps({"fingerprint": "abc", "views": [{"view": [0, 0]}], "work": []}))
    assert recorded_so_far(path, "abc")["views"] == [{"view": [0, 0]}]
    with pytest.raises(SystemExit, match="recorded under other settings"):
        recorded_so_far(path, "xyz")


def test_logged_work_is_merged_once(tmp_path) -> None:
    run = RunDir(tmp_path)
    lines = [{"kind": "render", "key": "a", "seconds": 1.0}, {"kind": "finetune", "key": "b", "seconds": 2.0}]
    run.work_log.write_text("".join(json.dumps(w) + "\n" for w in lines))
    assert merged_work(lines[:1], run) == lines
    assert merged_work(lines, run) == lines


def test_a_mounts_record_keeps_its_sums_and_its_counts_per_view() -> None:
    per_view = [{"view": [0.0, 0.0], "successes": 3, "trials": 4, "rate": 0.75, "camera": "x"},
                {"view": [45.0, 0.0], "successes": 0, "trials": 4, "rate": 0.0, "camera": "y"}]  # fmt: skip
    record = view_record(Viewpoint(25.71, 0), {"successes": 3, "trials": 8, "per_view": per_view, "policy": "p"})
    assert record == {
        "view": [25.71, 0.0],
        "successes": 3,
        "trials": 8,
        "per_view": [
            {"view": [0.0, 0.0], "successes": 3, "trials": 4},
            {"view": [45.0, 0.0], "successes": 0, "trials": 4},
        ],
    }


def test_the_shipped_landscape_answers_the_lift_configs_searches() -> None:
    """Its fingerprint is still the Lift table's and the K-view config's (a setting that changes what a
    fine-tune or evaluation does must change it): `study.recorded` takes its counts for them."""
    from vantage.pipeline.recorded import RecordedAnswers

    path = ROOT / "benchmarks" / "landscapes" / "lift_bc_cpu_v2.json"
    for config in ("configs/lift_cpu_table1.yaml", "configs/lift_cpu_sets.yaml"):
        cfg = load_config(ROOT / config)
        answers = RecordedAnswers.load(path, cfg)
        mounts = [Viewpoint(h, v) for h, v in cfg.study.optimizer["candidates"]]
        assert all(answers.answer((m,)) is not None for m in mounts)
        assert answers.answer((Viewpoint(51.43, 30),))["successes"] == 24


def test_the_section_names_the_pi0_a_landscape_started_from() -> None:
    """Another task's landscape says which checkpoint it fine-tuned, or that its run trained π0."""
    shipped = load_config(ROOT / "configs/lift_cpu_table1.yaml")
    assert shipped.policy.checkpoint and shipped.policy.checkpoint in pi0_origin(shipped)
    trained = config_from_dict({"task": "PickPlaceCan", "demos": {"episodes": 7}, "policy": {"family": "act"}})
    assert pi0_origin(trained) == "`act` `cpu` trained on D0, 7 demos"


def test_workers_spread_the_work_without_changing_the_fingerprint() -> None:
    """A sitting that leaves a core to other work records into the same partial landscape."""
    cfg = load_config(ROOT / "configs/lift_cpu_table1.yaml")
    one = with_workers(cfg, 1)
    assert one.execution.workers == 1 and cfg.execution.workers != 1
    assert landscape_fingerprint(one) == landscape_fingerprint(cfg)
    assert with_workers(cfg, None) is cfg
    with pytest.raises(SystemExit, match="--workers 0: give 1 or more"):
        with_workers(cfg, 0)
