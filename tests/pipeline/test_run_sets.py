"""Set strategies and equal-data columns through `vantage run`: every fine-tune from π0, each view's own
share of the demonstrations, renders made ahead only when a batch needs several views."""

from __future__ import annotations

import collections
import json
import shutil
from pathlib import Path

import pytest

from run_records import TINY
from run_records import done_work as _done_work
from vantage.pipeline.artifacts import RunDir, view_name
from vantage.pipeline.config import config_from_dict
from vantage.pipeline.jobs import CandidateJob
from vantage.pipeline.rounds import renders_ahead
from vantage.pipeline.run import run_pipeline
from vantage.pipeline.run_results import load_results
from vantage.viewpoints import Viewpoint

pytestmark = pytest.mark.slow


@pytest.mark.e2e  # a minute or more: make test-e2e and CI run it, make test leaves it out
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


@pytest.mark.e2e  # 10 s or more: make test-e2e and CI run it, make test leaves it out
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


@pytest.mark.e2e  # a minute or more: make test-e2e and CI run it, make test leaves it out
def test_a_plan_search_column_fine_tunes_whole_plans_and_resumes_without_new_work(local_run, tmp_path) -> None:
    """plan_search (K = 2): every fine-tune is one plan of two distinct views from π0, the final choice is
    the best observed plan, Table 2 has its column, and a second run finds all of it by key."""
    out, _ = local_run
    copy = tmp_path / "run"
    shutil.copytree(out, copy)
    cfg = config_from_dict({**TINY, "compare": [{"name": "plans2", "strategy": "plan_search", "set_size": 2}]})
    (plans,) = run_pipeline(cfg, copy, resume=True, progress=False).strategies
    assert len(plans.trials) == 3  # two design plans, one round of one
    assert all(len(set(map(tuple, t.views))) == 2 and t.context == 1 for t in plans.trials)
    assert len({frozenset(map(tuple, t.views)) for t in plans.trials}) == 3
    done = [t for t in plans.trials if t.state == "done"]
    assert plans.best.id == max(done, key=lambda t: (t.rate, t.trials, -t.id)).id
    for t in plans.trials:
        datasets = json.loads((copy / t.policy / "policy.json").read_text())["datasets"]
        assert datasets[0]["name"] == "view_0_0.hdf5" and len(datasets) == 3
    again = run_pipeline(cfg, copy, resume=True, progress=False)
    assert [t.views for t in again.strategies[0].trials] == [t.views for t in plans.trials]
    assert max(_done_work(copy).values()) == 1  # nothing was done twice
    assert again.tables.table2.columns == ["base", "plans2"]
