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
from vantage import protocols
from vantage.errors import VantageError
from vantage.pipeline.artifacts import RunDir, view_name
from vantage.pipeline.config import config_from_dict
from vantage.pipeline.jobs import CandidateJob
from vantage.pipeline.rounds import renders_ahead
from vantage.pipeline.run import run_pipeline
from vantage.pipeline.run_results import RunResults, load_results
from vantage.viewpoints import Viewpoint

pytestmark = pytest.mark.slow


@pytest.fixture
def local_run(tiny_run) -> tuple[Path, RunResults]:
    """The shared tiny run (tests that change a run work on a copy of its folder)."""
    return tiny_run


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


def test_artifacts_of_an_older_protocol_are_refused_then_recomputed(local_run, tmp_path: Path, monkeypatch) -> None:
    out, results = local_run
    copy = tmp_path / "run"
    shutil.copytree(out, copy)
    monkeypatch.setitem(protocols.PROTOCOLS, "evaluation", (3, "a changed evaluation protocol"))
    cfg = config_from_dict({**TINY, "execution": {"executor": "local", "workers": 1}})  # in-process: sees the patch
    with pytest.raises(VantageError, match=r"evaluation \(made with protocol 2, now 3\).*--recompute-stale"):
        run_pipeline(cfg, copy, resume=True, progress=False)
    before = _done_work(copy)
    again = run_pipeline(cfg, copy, resume=True, recompute_stale=True, progress=False)
    redone = collections.Counter(kind for kind, _ in _done_work(copy) - before)
    assert redone["evaluate"] > 0 and redone["finetune"] == redone["train"] == redone["demos"] == 0
    assert _observed(again) == _observed(results)  # the same policies and scenes: the same counts again
    assert json.loads((copy / "run.json").read_text())["protocols"]["evaluation"] == 3


def test_a_run_from_before_per_view_scenes_has_its_evaluations_recomputed(tmp_path: Path) -> None:
    """A folder made under evaluation protocol 1 (shared scenes, their keys unchanged since) is refused on
    resume; with --recompute-stale its evaluations are made again with per-view scenes, nothing else."""
    shared = {**TINY, "evaluation": {**TINY["evaluation"], "scenes": "shared"}}
    out = tmp_path / "old"
    old = run_pipeline(config_from_dict(shared), out, progress=False)
    assert old.evaluation.scenes == "shared" and old.base.final.views.method == "scene-clustered t"
    state = json.loads((out / "run.json").read_text())
    (out / "run.json").write_text(json.dumps({**state, "protocols": {**state["protocols"], "evaluation": 1}}))
    with pytest.raises(VantageError, match=r"evaluation \(made with protocol 1, now 2\)"):
        run_pipeline(config_from_dict(TINY), out, resume=True, progress=False)
    before = _done_work(out)
    again = run_pipeline(config_from_dict(TINY), out, resume=True, recompute_stale=True, progress=False)
    redone = collections.Counter(kind for kind, _ in _done_work(out) - before)
    assert redone["evaluate"] > 0 and redone["train"] == redone["demos"] == 0
    assert again.evaluation.scenes == "per_view" and again.base.final.views.method == "wilson"
    strategy = again.strategies[0]
    assert strategy.final.vs_base is not None and strategy.final.vs_base.views.clusters == 2  # 2 views × 1 rollout


def test_an_edited_evaluation_is_recomputed_not_used(local_run, tmp_path: Path) -> None:
    out, results = local_run
    copy = tmp_path / "run"
    shutil.copytree(out, copy)
    # a moving-path evaluation: only the final evaluation makes those, so the resume must read it (the
    # first file by name may be a candidate's objective evaluation, which a resume never reads again)
    edited = next(p for p in sorted((copy / "evals").glob("*.json")) if json.loads(p.read_text())["view"] is None)
    record = json.loads(edited.read_text())
    edited.write_text(json.dumps({**record, "trials": record["trials"] + 1}))  # an edit the reader cannot see
    again = run_pipeline(config_from_dict(TINY), copy, resume=True, progress=False)
    assert _observed(again) == _observed(results) and _finals(again) == _finals(results)
    assert json.loads(edited.read_text())["trials"] == record["trials"]
    assert collections.Counter(k for k, _ in _done_work(copy) - _done_work(out))["evaluate"] == 1


def rerun_with_evaluation(local_run, tmp_path: Path, **evaluation) -> tuple[Path, RunResults, collections.Counter]:
    """A copy of the tiny run resumed with these ``evaluation`` keys changed: (its folder, its results,
    the work it did). Its search must be the tiny run's own."""
    out, results = local_run
    copy = tmp_path / "run"
    shutil.copytree(out, copy)
    before = _done_work(copy)
    changed = {**TINY, "evaluation": {**TINY["evaluation"], **evaluation}}
    again = run_pipeline(config_from_dict(changed), copy, resume=True, progress=False)
    assert _observed(again) == _observed(results)  # the search itself is untouched
    return copy, again, _done_work(copy) - before


def test_final_seed_reevaluates_on_held_out_scenes_only(local_run, tmp_path: Path) -> None:
    out, results = local_run
    copy, again, new = rerun_with_evaluation(local_run, tmp_path, final_seed=1)
    assert again.evaluation.final_seed == 1 and results.evaluation.final_seed == 0
    assert {kind for kind, _ in new} == {"evaluate"}, "only the final evaluation runs again"
    cameras = sum(w["cameras"] for w in RunDir(copy).work()[len(RunDir(out).work()) :])
    distinct_policies = len({results.base.policy, results.strategies[0].best.policy})
    assert cameras == distinct_policies * (2 + 6)  # the final views (the default one among them), 6 paths
    for final in _finals(again):
        assert final.views.trials == 2 and final.dynamic.trials == 6


def test_the_default_view_row_takes_its_own_rollouts(local_run, tmp_path: Path) -> None:
    """``final_default_rollouts`` measures the default view's row apart: only that job runs again, and the
    default view among the final views keeps their count (the over-Θ cell weighs every view alike)."""
    _, results = local_run
    _, again, new = rerun_with_evaluation(local_run, tmp_path, final_default_rollouts=3)
    assert {kind for kind, _ in new} == {"evaluate"} and sum(new.values()) == 2  # π0's and the selection's
    assert again.evaluation.final_default_rollouts == 3
    for final, earlier in zip(_finals(again), _finals(results), strict=True):
        assert final.default.trials == 3 and earlier.default.trials == 1
        assert final.views == earlier.views and final.dynamic == earlier.dynamic


def test_ray_executor_gives_the_same_study(local_run, tmp_path: Path) -> None:
    _, results = local_run
    cfg = config_from_dict({**TINY, "execution": {"executor": "ray", "workers": 2}})
    ray_results = run_pipeline(cfg, tmp_path / "run", progress=False)
    assert _observed(ray_results) == _observed(results)
    assert _finals(ray_results) == _finals(results)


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


def test_a_set_study_runs_through_the_cli_and_every_fine_tune_starts_from_pi0(tmp_path) -> None:
    """vantage_set (K = 2, two fine-tunes a stage) beside grid_set (grid-2) in one `vantage run`, each
    view's data one of the two demos (``demos.per_view``: K views × N demos for equal data)."""
    import subprocess
    import sys

    import yaml

    config = {**TINY, "name": "sets", "study": {**TINY["study"], "n_init": 1, "set_size": 2},
              "demos": {**TINY["demos"], "per_view": 1},
              "compare": [{"name": "vset", "strategy": "vantage_set"},
                          {"name": "vcover", "strategy": "vantage_cover"},
                          {"name": "grid2", "strategy": "grid_set", "vr_views": 2}]}  # fmt: skip
    path, out = tmp_path / "sets.yaml", tmp_path / "run"
    path.write_text(yaml.safe_dump(config))
    done = subprocess.run([sys.executable, "-m", "vantage.cli.main", "run", str(path), "--out", str(out)],
                          capture_output=True, text=True)  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    results = load_results(out)
    vset, vcover, grid2 = results.strategies
    assert [len(t.views) for t in vset.trials] == [1, 1, 2, 2]  # stage 2 fine-tunes on S ∪ {θ}
    stage_one = vset.trials[:2]
    chosen = max(stage_one, key=lambda t: (t.rate, t.trials, -t.id)).views[0]
    assert all(t.views[0] == chosen and t.context == 1 and t.views[1] != chosen for t in vset.trials[2:])
    assert [len(t.views) for t in grid2.trials] == [2]
    # vantage_cover: vantage_set's first stage (the same fine-tunes), then one fine-tune on the two views
    assert [t.views for t in vcover.trials[:2]] == [t.views for t in stage_one]
    assert [t.policy for t in vcover.trials[:2]] == [t.policy for t in stage_one]
    assert len(vcover.trials) == 3 and sorted(vcover.trials[2].views) == sorted(t.views[0] for t in stage_one)
    assert vcover.best.id == vcover.trials[2].id
    assert vset.best.id in {t.id for t in vset.trials[2:]}  # the final choice is a fine-tune on K views
    pi0 = json.loads(next((out / "policies").glob("pi0-*/policy.json")).read_text())
    finetunes = [json.loads(p.read_text()) for p in (out / "policies").glob("ft-*/policy.json")]
    assert len(finetunes) == 6 and all(ft["base"]["key"] == pi0["key"] for ft in finetunes)  # never cumulative
    assert sorted(len(ft["datasets"]) for ft in finetunes) == [2, 2, 3, 3, 3, 3]  # D0 + the views' data
    for ft in finetunes:  # D0 whole, every view's data its first demo only
        assert ft["datasets"][0]["name"] == "view_0_0.hdf5"
        assert all(d["name"].endswith("_first1.hdf5") for d in ft["datasets"][1:])
    assert results.tables.table2.columns == ["base", "grid2", "vset", "vcover"]
    # the budget each strategy's search used: fine-tunes, views recorded (one demo each here), CPU time
    assert (vset.budget.finetunes, vset.budget.views, vset.budget.demos) == (4, 4, 4)
    assert (grid2.budget.finetunes, grid2.budget.views, grid2.budget.demos) == (1, 2, 2)
    assert (vcover.budget.finetunes, vcover.budget.views, vcover.budget.demos) == (3, 2, 2)
    work = list(RunDir(out).work())
    everything = round(sum(w["seconds"] for w in work) / 60, 1)
    for strategy in (vset, grid2, vcover):  # its own fine-tunes and their evaluations, and renders of its views
        policies = {Path(t.policy).name for t in strategy.trials}
        own = sum(w["seconds"] for w in work if (w["kind"] == "finetune" and f"ft-{w['key']}" in policies)
                  or (w["kind"] == "evaluate" and w.get("policy") in policies))  # fmt: skip
        assert own > 0 and round(own / 60, 1) <= strategy.budget.cpu_minutes <= everything, strategy.name
    assert "<h3>Budget</h3>" in (out / "report" / "report.html").read_text()


def test_a_column_with_its_own_demos_per_view_fine_tunes_on_that_many_at_equal_total_demos(local_run, tmp_path) -> None:
    """VR-2 on each view's two demos beside VR-2 on its first one (``demos_per_view``), in one run: the
    same views, two fine-tunes and two stores, and each column's budget counts its own demonstrations."""
    out, _ = local_run
    copy = tmp_path / "run"
    shutil.copytree(out, copy)
    compare = [{"name": "vr2", "strategy": "vr", "vr_views": 2},
               {"name": "vr2_half", "strategy": "vr", "vr_views": 2, "demos_per_view": 1}]  # fmt: skip
    both = run_pipeline(config_from_dict({**TINY, "compare": compare}), copy, resume=True, progress=False)
    whole, half = both.strategies
    assert whole.trials[0].views == half.trials[0].views  # the same seed suggests the same views
    assert whole.trials[0].policy != half.trials[0].policy
    assert len(list((copy / "studies").glob("vr2*.sqlite"))) == 2
    datasets = {
        name: json.loads((copy / s.trials[0].policy / "policy.json").read_text())["datasets"]
        for name, s in (("whole", whole), ("half", half))
    }
    assert all(d["name"].endswith("_first1.hdf5") for d in datasets["half"][1:])
    assert not any("_first" in d["name"] for d in datasets["whole"])
    assert (whole.budget.views, whole.budget.demos) == (2, 4) and (half.budget.views, half.budget.demos) == (2, 2)
    assert whole.final is not None and half.final is not None
    # the round's two VR fine-tunes rendered their views as render jobs first: each (view, demos) once
    work = _done_work(copy)
    renders = collections.Counter(key.split("/")[-1] for kind, key in work if kind == "render")
    views = [view_name(Viewpoint(*v)) for v in whole.trials[0].views]
    assert all(renders[f"{name}.hdf5"] == 1 and renders[f"{name}_first1.hdf5"] == 1 for name in views), renders
    assert max(work.values()) == 1


def test_only_a_batch_with_a_fine_tune_on_several_views_renders_ahead(tmp_path) -> None:
    """Single-view fine-tunes render their own view side by side; one on K views would render them in
    turn, so the batch's every view (per demonstrations count) becomes a render job of its own."""
    cfg = config_from_dict(TINY)
    half = config_from_dict({**TINY, "demos": {**TINY["demos"], "per_view": 1}})
    a, b, c = Viewpoint(0, 0), Viewpoint(30, 0), Viewpoint(45, 15)

    def job(config, *views):
        return CandidateJob(config, str(tmp_path), "pi0", "d0", views)

    assert renders_ahead([job(cfg, a), job(cfg, b), job(half, c)]) == []
    renders = renders_ahead([job(cfg, a), job(cfg, b), job(cfg, a, c), job(half, a, b)])
    assert [(r.view, r.cfg.demos.per_view) for r in renders] == [(a, None), (b, None), (c, None), (a, 1), (b, 1)]
    assert all(r.run_dir == str(tmp_path) for r in renders)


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
