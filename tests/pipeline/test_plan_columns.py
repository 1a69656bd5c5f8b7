"""Camera-plan columns in `vantage run`: a camera per demonstration as a column beside the strategies, one
fine-tune of π0 on D0 ∪ its rendering, evaluated on the run's final cameras and scenes, repeated per seed."""

import json
import shutil

import h5py
import pytest

from run_records import TINY, done_work
from vantage.data.camera_plans import CameraPlan
from vantage.errors import VantageError
from vantage.landscapes.recorded import landscape_fingerprint
from vantage.pipeline.config import config_from_dict
from vantage.pipeline.plan_columns import plan_finetune_key
from vantage.pipeline.results import seed_summary
from vantage.pipeline.run import run_pipeline
from vantage.pipeline.run_results import Cell, FinalSummary, PlanResult, StrategyResult

UNIFORM = {"name": "uni", "cameras": "uniform", "demos": 2}
UNIFORM_PLAN = CameraPlan("uniform", 2, 1, 0)


def test_plan_columns_repeat_per_seed_and_keep_the_runs_keys():
    plain = config_from_dict(TINY)
    with_plan = config_from_dict({**TINY, "camera_plans": [UNIFORM]})
    seeded = config_from_dict({**TINY, "camera_plans": [UNIFORM], "seeds": [0, 2]})
    assert [(e.name, e.column, e.seed) for e in seeded.plan_entries()] == [("uni-s0", "uni", 0), ("uni-s2", "uni", 2)]
    s0, s2 = seeded.plan_entries()
    assert s0.plan(seeded.seed).seed == 0 and s2.plan(seeded.seed).seed == 2  # each seed its own draw
    plan = with_plan.plan_entries()[0].plan(with_plan.seed)
    # at the run's own seed the key a run without seeds gives; another seed fine-tunes apart
    assert plan_finetune_key(seeded.for_plan(s0), s0.plan(0)) == plan_finetune_key(with_plan, plan)
    assert plan_finetune_key(seeded.for_plan(s2), s2.plan(0)) != plan_finetune_key(with_plan, plan)
    assert landscape_fingerprint(with_plan) == landscape_fingerprint(plain)  # a view's counts do not depend on it
    assert config_from_dict({**TINY, "camera_plans": [UNIFORM], "seeds": [0, 1], "reference": "uni"})


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"camera_plans": [UNIFORM, UNIFORM]}, "two entries share a name"),
        ({"camera_plans": [{**UNIFORM, "demos": 3}]}, "camera_plans uni: demos = 3 exceeds demos.episodes = 2"),
        ({"camera_plans": [{**UNIFORM, "cameras": "orbit"}]}, "camera_plans.0.cameras"),
        ({"camera_plans": [{**UNIFORM, "name": "base"}]}, "'base' names the π0 column"),
    ],
)
def test_bad_plan_columns_are_one_line(change, message):
    with pytest.raises(VantageError, match=message):
        config_from_dict({**TINY, **change})


def test_the_summary_over_seeds_takes_plan_columns_as_columns():
    def final(rate: float) -> FinalSummary:
        return FinalSummary(views=Cell(successes=round(rate * 100), trials=100, mean=rate))

    ref = [StrategyResult(name=f"vr-s{s}", final=final(0.3 + s / 10), column="vr", seed=s) for s in (0, 1)]
    plans = [PlanResult(name=f"uni-s{s}", final=final(0.4 + s / 10), column="uni", seed=s) for s in (0, 1)]
    summary = seed_summary([*ref, *plans], "vr", [0, 1])
    assert [c.column for c in summary.columns] == ["vr", "uni"]
    assert summary.columns[1].vs_reference_per_seed == pytest.approx([0.1, 0.1])


@pytest.mark.e2e  # half a minute or more: make test-e2e and CI run it
def test_a_plan_column_is_fine_tuned_once_and_paired_with_pi0(tiny_run, tmp_path):
    run_dir = tmp_path / "run"
    shutil.copytree(tiny_run[0], run_dir)
    before = done_work(run_dir)
    cfg = config_from_dict({**TINY, "camera_plans": [UNIFORM, {"name": "stair", "cameras": "stair", "demos": 2,
                                                               "views_per_demo": 2}]})  # fmt: skip
    results = run_pipeline(cfg, run_dir, resume=True, progress=False)
    uni, stair = results.plans
    assert uni.cameras == {"kind": "uniform", "demos": 2, "views_per_demo": 1, "seed": 0}
    assert (uni.demos, stair.demos) == (2, 4)
    assert uni.final.views.trials == results.base.final.views.trials == 2  # the run's final views and rollouts
    assert uni.final.vs_base.views.clusters == 2  # paired with π0 scene for scene
    assert [p.path for p in uni.final.per_path] == [p.path for p in results.base.final.per_path]
    assert uni.cpu_minutes is not None
    added = done_work(run_dir) - before
    assert sum(n for (kind, _), n in added.items() if kind == "finetune") == 2  # one each, the rest reused
    assert sum(n for (kind, _), n in added.items() if kind == "train") == 0
    plans = set()
    for rendered in (run_dir / "data").glob("*/cameras_*.hdf5"):  # each plan's rendering beside D0
        with h5py.File(rendered) as f:
            plans.add(json.loads(f["data"].attrs["vantage_camera_plan"])["kind"])
    assert plans == {"uniform", "stair"}
    saved = json.loads((run_dir / "results.json").read_text())
    assert [p["name"] for p in saved["plans"]] == ["uni", "stair"]
    report = (run_dir / "report" / "report.html").read_text()
    assert "camera plan: stair, 2 demos × 2 views (seed 0)" in report
    again = done_work(run_dir)
    run_pipeline(cfg, run_dir, resume=True, progress=False)  # every job found by key
    assert done_work(run_dir) == again


def test_only_keeps_the_named_columns_with_their_keys_and_refuses_other_names():
    from vantage.pipeline.jobs import finetune_key
    from vantage.viewpoints import Viewpoint

    compare = [{"name": "vr2", "strategy": "vr", "vr_views": 2}, {"name": "rnd", "strategy": "random"}]
    full = config_from_dict({**TINY, "compare": compare, "camera_plans": [UNIFORM], "reference": "vr2"})
    plans_only = full.only(["uni"])
    assert plans_only.entries() == [] and [e.name for e in plans_only.plan_entries()] == ["uni"]
    assert plans_only.reference is None
    assert plan_finetune_key(plans_only, UNIFORM_PLAN) == plan_finetune_key(full, UNIFORM_PLAN)
    one = full.only(["rnd"])
    assert [e.name for e in one.entries()] == ["rnd"] and one.plan_entries() == []
    view = [Viewpoint(45, 15)]
    assert finetune_key(one.for_entry(one.entries()[0]), view) == finetune_key(full.for_entry(full.entries()[1]), view)
    with pytest.raises(VantageError, match=r"--only nope: name columns of tiny: vr2, rnd, uni") as err:
        full.only(["nope"])
    assert "\n" not in str(err.value)
    assert [e.name for e in config_from_dict(TINY).columns()] == ["vantage"]  # no compare: the study's strategy


@pytest.mark.e2e  # half a minute or more: make test-e2e and CI run it
def test_a_run_of_only_its_plan_column_then_of_all_reuses_that_column(tiny_run, tmp_path, capsys):
    import yaml

    from vantage.cli.main import main

    run_dir = tmp_path / "run"
    shutil.copytree(tiny_run[0], run_dir)
    config = tmp_path / "run.yaml"
    config.write_text(yaml.safe_dump({**TINY, "camera_plans": [UNIFORM]}))
    assert main(["run", str(config), "--out", str(run_dir), "--resume", "--only", "uni"]) == 0
    saved = json.loads((run_dir / "results.json").read_text())
    assert saved["strategies"] == [] and [p["name"] for p in saved["plans"]] == ["uni"]
    assert (run_dir / "report" / "report.html").exists()
    after_plan = done_work(run_dir)
    assert main(["run", str(config), "--out", str(run_dir), "--resume"]) == 0  # every column: the plan is found
    added = done_work(run_dir) - after_plan
    assert sum(n for (kind, _), n in added.items() if kind == "finetune") == 0  # the tiny run's search, too
    assert [s["name"] for s in json.loads((run_dir / "results.json").read_text())["strategies"]] == ["vantage"]
    capsys.readouterr()
