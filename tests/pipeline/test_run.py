"""A tiny full study end to end (real robosuite, robomimic BC, BoTorch), through both executors; resumes
that reuse every finished job; its report opened in headless Chromium. (Kills at random moments are the
fault tests' part.)"""

from __future__ import annotations

import collections
import json
import shutil
from pathlib import Path

import pytest

from chromium import find_chromium, load_page
from run_records import TINY
from run_records import done_work as _done_work
from run_records import finals as _finals
from run_records import observed as _observed
from toy_strategy import diagonal_view
from vantage.errors import VantageError
from vantage.pipeline.artifacts import RunDir
from vantage.pipeline.config import config_from_dict
from vantage.pipeline.run import run_pipeline
from vantage.pipeline.run_results import load_results

pytestmark = pytest.mark.slow


def test_local_run_writes_results_and_report(local_run) -> None:
    out, results = local_run
    (vantage,) = results.strategies
    assert len(vantage.trials) == 3 and all(t.state == "done" for t in vantage.trials)
    assert [t.round for t in vantage.trials] == [1, 1, 2]
    assert all(t.trials == 2 for t in vantage.trials)  # 2 objective views x 1 rollout
    assert len(vantage.snapshots) == 1  # the BO round fitted a GP on the two initial views
    for final in _finals(results):
        assert final.default.trials == 1
        assert final.views.trials == 2 and len(final.per_view) == 2
        assert final.dynamic.trials == 6 and len(final.per_path) == 6
    assert results.tables.table1.columns == ["base", "vantage"]
    best = vantage.best
    assert best.rate == max(t.rate for t in vantage.trials)
    assert (out / best.policy / "policy.json").exists()
    assert load_results(out) == results  # the file holds what the run returned
    assert json.loads((out / "results.json").read_text())["strategies"][0]["trials"] == vantage.as_json()["trials"]
    assert (out / "report" / "report.html").exists()
    work = _done_work(out)
    assert max(work.values()) == 1, "a piece of work was done twice"
    kinds = collections.Counter(kind for kind, _ in work)
    assert kinds["finetune"] == 3 and kinds["train"] == 1 and kinds["demos"] == 1


def test_rerun_without_resume_is_refused_and_resume_redoes_nothing(local_run, tmp_path: Path) -> None:
    out, results = local_run
    out = Path(shutil.copytree(out, tmp_path / "run"))  # the shared folder stays as the run left it
    with pytest.raises(VantageError, match="--resume"):
        run_pipeline(config_from_dict(TINY), out, progress=False)
    before = RunDir(out).work()
    again = run_pipeline(config_from_dict(TINY), out, resume=True, progress=False)
    assert RunDir(out).work() == before
    assert len(results.sittings) == 1 and len(again.sittings) == 2  # each sitting is recorded
    assert _observed(again) == _observed(results) and _finals(again) == _finals(results)


def test_a_folder_of_jobs_artifacts_without_a_run_is_taken_over_with_resume(local_run, tmp_path: Path) -> None:
    """A landscape's jobs fill a run folder before any run: --resume adopts the artifacts (they are keyed)."""
    out, results = local_run
    copy = tmp_path / "run"
    shutil.copytree(out, copy)
    for name in ("run.json", "config.yaml", "results.json", "report", "studies"):
        path = copy / name
        shutil.rmtree(path) if path.is_dir() else path.unlink()
    assert RunDir(copy).holds_only_artifacts()
    with pytest.raises(VantageError, match="holds jobs' artifacts but no run: pass --resume"):
        run_pipeline(config_from_dict(TINY), copy, progress=False)
    before = _done_work(copy)
    again = run_pipeline(config_from_dict(TINY), copy, resume=True, progress=False)
    redone = collections.Counter(kind for kind, _ in _done_work(copy) - before)
    assert redone["finetune"] == redone["train"] == redone["demos"] == 0
    assert _observed(again) == _observed(results)
    stray = tmp_path / "other"
    (stray / "data").mkdir(parents=True)
    (stray / "notes.txt").write_text("mine")
    with pytest.raises(VantageError, match="is not empty and holds no run"):
        run_pipeline(config_from_dict(TINY), stray, resume=True, progress=False)


@pytest.mark.e2e  # 10 s or more: make test-e2e and CI run it, make test leaves it out
def test_larger_budget_reuses_every_finished_job(local_run, tmp_path: Path) -> None:
    out, results = local_run
    copy = tmp_path / "run"
    shutil.copytree(out, copy)
    bigger = {**TINY, "study": {**TINY["study"], "rounds": 2}}
    more = run_pipeline(config_from_dict(bigger), copy, resume=True, progress=False)
    assert _observed(more)[:3] == _observed(results) and len(_observed(more)) == 4
    work = _done_work(copy)
    assert max(work.values()) == 1
    kinds = collections.Counter(kind for kind, _ in work)
    assert kinds["finetune"] == 4 and kinds["train"] == 1 and kinds["demos"] == 1


@pytest.mark.e2e  # a minute or more: make test-e2e and CI run it, make test leaves it out
def test_a_registered_toy_strategy_runs_through_vantage_run(local_run, tmp_path: Path) -> None:
    """A strategy defined outside the package (tests/toy_strategy.py) joins a comparison by its name."""
    out, _ = local_run
    copy = tmp_path / "run"
    shutil.copytree(out, copy)
    compare = [{"name": "vantage", "strategy": "vantage"}, {"name": "diagonal", "strategy": "diagonal"}]
    both = run_pipeline(config_from_dict({**TINY, "compare": compare}), copy, resume=True, progress=False)
    toy = next(s for s in both.strategies if s.strategy == "diagonal")
    assert [t.views for t in toy.trials] == [[tuple(diagonal_view(k).as_list())] for k in range(3)]
    assert all(t.state == "done" for t in toy.trials) and toy.final is not None
    assert both.tables.table1.columns == ["base", "diagonal", "vantage"]  # its table_order: before the method
    assert (copy / "report" / "report.html").exists()
    work = _done_work(copy)
    assert max(work.values()) == 1 and collections.Counter(k for k, _ in work)["finetune"] == 6


def test_the_study_keeps_each_fine_tunes_per_view_results(local_run) -> None:
    from vantage.study import Study

    out, results = local_run
    with Study.open(out / results.strategies[0].store, write=False) as study:
        assert study.config.objective_views == ((0.0, 0.0), (45.0, 15.0))
        trials = study.trials()
    assert len(trials) == 3
    for trial in trials:
        assert [r.view.as_list() for r in trial.per_view] == [[0.0, 0.0], [45.0, 15.0]]
        assert sum(r.trials for r in trial.per_view) == trial.trials == 2
        assert sum(r.successes for r in trial.per_view) == trial.successes
    vantage = results.strategies[0]
    assert vantage.selection == "best_observed" and vantage.estimate == vantage.best.rate  # the default rule


# ---------------------------------------------------------------- the report in a real browser (headless Chromium)

CHROMIUM = find_chromium()
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None, reason="headless Chromium not found: install Debian's chromium package (make setup does)"
)


@needs_chromium
def test_the_report_of_a_run_loads_whole_in_chromium(local_run) -> None:
    """Every image loads, the tables are there, and the page logs no error."""
    out, results = local_run
    report = load_page(out / "report" / "report.html", CHROMIUM)
    assert report.errors == []
    assert len(report.images) >= 3 and report.broken_images == []
    assert all(image["width"] >= 400 for image in report.images)
    assert report.tables >= 2 and report.rows > len(results.strategies)
    assert results.name in report.title


@needs_chromium
def test_a_missing_picture_is_seen_by_the_browser(local_run, tmp_path) -> None:
    """The check can fail: the same report with one picture removed shows a broken image and an error."""
    out, _ = local_run
    copy = Path(shutil.copytree(out / "report", tmp_path / "report"))
    missing = sorted(copy.glob("*.png"))[0]
    missing.unlink()
    report = load_page(copy / "report.html", CHROMIUM)
    assert report.broken_images == [missing.name]
    assert any("ERR_FILE_NOT_FOUND" in error and missing.name in error for error in report.errors)


def test_a_config_asking_for_more_steps_trains_its_pi0_on_from_the_shorter_one(local_run, tmp_path) -> None:
    """A finished π0 of fewer steps in the run folder is the longer run stopped earlier: π0's job goes on
    from it, to the weights (and key) of the longer run trained from step 0; other settings start at 0."""
    from vantage.pipeline.jobs import BaseJob
    from vantage.training import read_checkpoint, train

    out, _ = local_run
    run = Path(shutil.copytree(out, tmp_path / "run"))
    (shorter,) = sorted((run / "policies").glob("pi0-*"))
    d0 = next(run.glob("data/*/view_0_0.hdf5"))
    more = config_from_dict({**TINY, "policy": {**TINY["policy"], "steps": 7}})
    longer = read_checkpoint(BaseJob(more, str(run), str(d0)).run())
    assert longer.meta["continued_from"] == {
        "path": str(shorter), "key": read_checkpoint(shorter).key, "steps": 4, "exact": True,
    }  # fmt: skip
    whole = train("bc", "cpu", [d0], tmp_path / "whole", overrides={"crop": None, "steps": 7}, progress=False)
    assert longer.meta["weights_sha256"] == whole.meta["weights_sha256"] and longer.key == whole.key
    other = config_from_dict(
        {**TINY, "policy": {**TINY["policy"], "steps": 7, "overrides": {"crop": None, "feature_dim": 32}}}
    )
    assert "continued_from" not in read_checkpoint(BaseJob(other, str(run), str(d0)).run()).meta


def test_a_given_checkpoint_is_checked_against_its_digest(local_run, tmp_path) -> None:
    """policy.checkpoint: a whole π0 is used as it is; one whose weights were edited is refused in one line."""
    from vantage.pipeline.jobs import BaseJob

    out, _ = local_run
    pi0 = tmp_path / "pi0"
    shutil.copytree(next((out / "policies").glob("pi0-*")), pi0)
    cfg = config_from_dict({**TINY, "policy": {"checkpoint": str(pi0)}})
    assert BaseJob(cfg, str(tmp_path / "run"), "unused-d0.hdf5").run() == str(pi0)
    weights = pi0 / "model.safetensors"
    data = bytearray(weights.read_bytes())
    data[len(data) // 2] ^= 0xFF  # one byte of the tensors, edited
    weights.write_bytes(bytes(data))
    with pytest.raises(VantageError, match="weights do not match the digest") as error:
        BaseJob(cfg, str(tmp_path / "run"), "unused-d0.hdf5").run()
    assert "\n" not in str(error.value)


def test_a_given_pi0_that_ignores_its_image_is_warned_of(local_run, tmp_path, capsys) -> None:
    """A π0 whose recorded reliance on its image is 0 (a dead encoder) is used, with one line saying so."""
    import json

    from vantage.pipeline.jobs import BaseJob

    out, _ = local_run
    pi0 = tmp_path / "pi0"
    shutil.copytree(next((out / "policies").glob("pi0-*")), pi0)
    cfg = config_from_dict({**TINY, "policy": {"checkpoint": str(pi0)}})
    BaseJob(cfg, str(tmp_path / "run"), "unused-d0.hdf5").run()
    assert "image encoder is dead" not in capsys.readouterr().err  # the tiny run's π0 sees
    meta = json.loads((pi0 / "policy.json").read_text())
    meta["reliance"]["agentview_image"]["ratio"] = 0.0  # what a dead encoder records
    (pi0 / "policy.json").write_text(json.dumps(meta))
    assert BaseJob(cfg, str(tmp_path / "run"), "unused-d0.hdf5").run() == str(pi0)
    err = capsys.readouterr().err
    assert "image encoder is dead" in err and err.count("\n") == 1
