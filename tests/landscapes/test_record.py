"""Recording a landscape: every candidate mount measured once, in a run folder whose jobs it reuses,
resumable across sittings through its partial file."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from run_records import TINY, done_work
from vantage.errors import SettingError, VantageError
from vantage.landscapes.record import Partial, partial_path, record_landscape, with_workers, work_minutes_per_candidate
from vantage.landscapes.recorded import landscape_fingerprint, read_landscape
from vantage.pipeline.artifacts import RunDir
from vantage.pipeline.config import config_from_dict, load_config
from vantage.pipeline.recorded import RecordedAnswers
from vantage.viewpoints import Viewpoint

ROOT = Path(__file__).resolve().parents[2]
MOUNTS = [[0.0, 0.0], [45.0, 15.0]]


def tiny_with_mounts():
    return config_from_dict({**TINY, "study": {**TINY["study"], "optimizer": {"candidates": MOUNTS}}})


def test_earlier_sittings_records_are_kept_only_under_the_same_fingerprint(tmp_path) -> None:
    path = tmp_path / "lift.partial.json"
    assert Partial.open(path, "abc").views == {}
    path.write_text(json.dumps({"fingerprint": "abc", "views": [{"view": [0, 0]}], "work": []}))
    assert Partial.open(path, "abc").views == {(0, 0): {"view": [0, 0]}}
    with pytest.raises(VantageError, match="recorded under other settings"):
        Partial.open(path, "xyz")
    assert partial_path(tmp_path / "lift.json") == tmp_path / "lift.partial.json"


def test_a_record_keeps_the_run_folders_new_work_once(tmp_path) -> None:
    run = RunDir(tmp_path / "run")
    run.root.mkdir()
    lines = [{"kind": "render", "key": "a", "seconds": 1.0}, {"kind": "finetune", "key": "b", "seconds": 2.0}]
    run.work_log.write_text("".join(json.dumps(w) + "\n" for w in lines))
    partial = Partial(tmp_path / "p.json", "abc", {}, lines[:1])
    partial.add({"view": [0.0, 0.0], "successes": 1, "trials": 2}, run)
    partial.add({"view": [30.0, 0.0], "successes": 0, "trials": 2}, run)
    written = json.loads((tmp_path / "p.json").read_text())
    assert written["work"] == lines and [r["view"] for r in written["views"]] == [[0.0, 0.0], [30.0, 0.0]]


def test_the_median_work_of_a_candidate_leaves_d0s_render_out() -> None:
    work = [{"kind": "render", "key": "data/view_0_0.hdf5", "seconds": 600.0},
            {"kind": "render", "key": "data/view_30_0.hdf5", "seconds": 60.0},
            {"kind": "finetune", "key": "f", "seconds": 120.0, "views": [[30, 0]]},
            {"kind": "finetune", "key": "g", "seconds": 999.0, "views": [[30, 0], [0, 0]]},
            {"kind": "evaluate", "key": "e", "seconds": 30.0, "cameras": 2}]  # fmt: skip
    assert work_minutes_per_candidate(work, n_views=2) == {"render": 1.0, "finetune": 2.0, "evaluate": 0.5}


def test_workers_spread_the_work_without_changing_the_fingerprint() -> None:
    cfg = load_config(ROOT / "configs/lift_cpu_table1.yaml")
    one = with_workers(cfg, 1)
    assert one.execution.workers == 1 and cfg.execution.workers != 1
    assert landscape_fingerprint(one) == landscape_fingerprint(cfg) and with_workers(cfg, None) is cfg
    with pytest.raises(SettingError, match="workers = 0: give 1 or more"):
        with_workers(cfg, 0)


def test_a_config_without_mounts_is_refused_before_any_work(tmp_path) -> None:
    with pytest.raises(VantageError, match=r"^study.optimizer.candidates is empty: .*list them in the config$"):
        record_landscape(config_from_dict(TINY), tmp_path / "run", tmp_path / "l.json", "l", progress=False)
    assert not (tmp_path / "run").exists()


@pytest.mark.slow
@pytest.mark.e2e  # 10 s or more: make test-e2e and CI run it, make test leaves it out
def test_a_landscape_recorded_in_a_run_folder_reuses_its_jobs_and_resumes_from_its_partial(tiny_run, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(tiny_run[0], out)  # other tests read the shared run folder: this one adds to a copy
    cfg = tiny_with_mounts()
    first = record_landscape(cfg, out, tmp_path / "tiny.json", "tiny", {"config": "tiny.yaml"}, progress=False)
    assert read_landscape(tmp_path / "tiny.json") == first and first["config"] == "tiny.yaml"
    assert [r["view"] for r in first["views"]] == MOUNTS and not partial_path(tmp_path / "tiny.json").exists()
    for record in first["views"]:  # the sums are the counts per objective view added up
        assert (record["successes"], record["trials"]) == tuple(
            sum(r[k] for r in record["per_view"]) for k in ("successes", "trials")
        )
    answers = RecordedAnswers.load(tmp_path / "tiny.json", cfg)  # the run's own config takes its counts
    answer = answers.answer((Viewpoint(45, 15),))
    assert (answer["successes"], answer["trials"]) == (first["views"][1]["successes"], first["views"][1]["trials"])
    # a later sitting: one mount recorded before (a count no job would give), the other still to measure
    marked = {**first["views"][0], "successes": 0, "trials": 99}
    partial_path(tmp_path / "again.json").write_text(
        json.dumps({"fingerprint": first["fingerprint"], "views": [marked], "work": []})
    )
    work_before = done_work(out)
    again = record_landscape(cfg, out, tmp_path / "again.json", "again", progress=False)
    assert again["views"] == [marked, first["views"][1]]
    assert done_work(out) == work_before  # the other mount's jobs were the run folder's, found by key
