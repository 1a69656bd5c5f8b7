"""A run folder made under older protocols or edited by hand: refused, then recomputed with --recompute-stale;
final evaluations re-run on held-out scenes or with their own default-view rollouts, nothing else."""

from __future__ import annotations

import collections
import json
import shutil
from pathlib import Path

import pytest

from run_records import TINY
from run_records import done_work as _done_work
from run_records import finals as _finals
from run_records import observed as _observed
from vantage import protocols
from vantage.errors import VantageError
from vantage.pipeline.artifacts import RunDir
from vantage.pipeline.config import config_from_dict
from vantage.pipeline.run import run_pipeline
from vantage.pipeline.run_results import RunResults

pytestmark = pytest.mark.slow


@pytest.mark.e2e  # 10 s or more: make test-e2e and CI run it, make test leaves it out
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


@pytest.mark.e2e  # a minute or more: make test-e2e and CI run it, make test leaves it out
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


@pytest.mark.e2e  # 10 s or more: make test-e2e and CI run it, make test leaves it out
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


@pytest.mark.e2e  # 10 s or more: make test-e2e and CI run it, make test leaves it out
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


@pytest.mark.e2e  # 10 s or more: make test-e2e and CI run it, make test leaves it out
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


def test_a_folder_that_keyed_a_given_pi0_by_its_path_is_refused_on_resume(tmp_path: Path) -> None:
    """Before checkpoint protocol 2 a given π0 was keyed by its folder's path: such a run folder is refused
    on resume (its fine-tunes' keys changed); one whose π0 it trained itself is not concerned."""
    root = Path(__file__).resolve().parents[2]
    given = {
        **TINY,
        "image_size": 84,
        "render_profile": "faces50",
        "policy": {"family": "bc", "preset": "cpu", "checkpoint": str(root / "checkpoints/lift_bc_cpu_faces50")},
    }
    folder = tmp_path / "old"
    folder.mkdir()
    before = {"state": "finished", "started": "2026-01-01T00:00:00Z", "sittings": [],
              "protocols": {**protocols.current(), "checkpoint": 1}}  # fmt: skip
    (folder / "run.json").write_text(json.dumps(before))
    with pytest.raises(VantageError, match=r"checkpoint \(made with protocol 1, now 2\).*--recompute-stale"):
        run_pipeline(config_from_dict(given), folder, resume=True, progress=False)
    from vantage.pipeline import run as run_module

    run_module._start(RunDir(folder), config_from_dict(TINY), resume=True, recompute_stale=False)  # no refusal
