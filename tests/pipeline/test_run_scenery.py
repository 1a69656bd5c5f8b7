"""Randomized scenery in `vantage run`: every evaluation of the run drawn in looks of its own, keyed apart
from the fixed arena's (whose keys, study stores and landscape fingerprints stay as they were)."""

import shutil

import pytest

from run_records import TINY, done_work
from vantage.errors import VantageError
from vantage.landscapes.recorded import landscape_fingerprint
from vantage.pipeline.artifacts import RunDir
from vantage.pipeline.config import config_from_dict
from vantage.pipeline.jobs import EvaluationJob, evaluation_key
from vantage.pipeline.rounds import open_study
from vantage.viewpoints import DEFAULT_VIEW

RANDOMIZED = {**TINY, "evaluation": {**TINY["evaluation"], "scenery": "randomized"}}


def test_a_randomized_scenery_keys_every_evaluation_and_study_apart(tmp_path):
    fixed, randomized = config_from_dict(TINY), config_from_dict(RANDOMIZED)
    explicit = config_from_dict({**TINY, "evaluation": {**TINY["evaluation"], "scenery": "fixed"}})
    key = evaluation_key(fixed, "p", DEFAULT_VIEW, 4, 0)
    assert (
        key == evaluation_key(explicit, "p", DEFAULT_VIEW, 4, 0) != evaluation_key(randomized, "p", DEFAULT_VIEW, 4, 0)
    )
    run = RunDir(tmp_path)
    stores = set()
    for c in (fixed, explicit, randomized):
        study = open_study(run, c, c.entries()[0])
        stores.add(study.path.name)
        study.close()
    assert len(stores) == 2  # fixed and explicitly fixed share a store; randomized has its own
    assert landscape_fingerprint(explicit) == landscape_fingerprint(fixed) != landscape_fingerprint(randomized)
    with pytest.raises(VantageError, match=r"evaluation\.scenery"):
        config_from_dict({**TINY, "evaluation": {**TINY["evaluation"], "scenery": "sunny"}})


def test_the_runs_evaluation_job_draws_the_randomized_scenery(tiny_run, tmp_path):
    run_dir, results = tmp_path / "run", tiny_run[1]
    shutil.copytree(tiny_run[0], run_dir)  # the shared run stays as it was
    base = str(run_dir / results.base.policy)
    cfg = config_from_dict(RANDOMIZED)
    before = done_work(run_dir)
    job = EvaluationJob(cfg, str(run_dir), base, (DEFAULT_VIEW,), 1, 7)
    (record,) = job.run()
    assert record["trials"] == 1
    made = done_work(run_dir) - before
    assert sum(n for (kind, _), n in made.items() if kind == "evaluate") == 1  # not the fixed arena's file
    again = done_work(run_dir)
    job.run()
    assert done_work(run_dir) == again


TRAINED_RANDOMIZED = {**TINY, "render_scenery": "randomized"}


def test_training_data_in_randomized_scenery_keys_pi0_its_fine_tunes_and_plans_apart(tmp_path):
    from vantage.data.camera_plans import CameraPlan
    from vantage.pipeline.jobs import base_key, finetune_key
    from vantage.pipeline.plan_columns import plan_data, plan_finetune_key
    from vantage.viewpoints import Viewpoint

    fixed, explicit = config_from_dict(TINY), config_from_dict({**TINY, "render_scenery": "fixed"})
    randomized = config_from_dict(TRAINED_RANDOMIZED)
    assert base_key(fixed) == base_key(explicit) != base_key(randomized)
    views = [Viewpoint(45, 15)]
    assert finetune_key(fixed, views) == finetune_key(explicit, views) != finetune_key(randomized, views)
    plan = CameraPlan("uniform", 2, 1, 0)
    assert plan_finetune_key(fixed, plan) != plan_finetune_key(randomized, plan)
    run = RunDir(tmp_path)
    assert plan_data(run, fixed, plan) != plan_data(run, randomized, plan, randomized.training_scenery())
    assert landscape_fingerprint(explicit) == landscape_fingerprint(fixed) != landscape_fingerprint(randomized)
    assert randomized.training_scenery().as_dict() == {"kind": "randomized", "seed": TINY["demos"]["seed"]}
    with pytest.raises(VantageError, match="render_scenery"):
        config_from_dict({**TINY, "render_scenery": "sunny"})


def test_d0_and_each_view_are_rendered_in_the_runs_training_scenery(tiny_run, tmp_path):
    from vantage.data.hdf5 import info
    from vantage.pipeline.jobs import DemosJob, RenderJob
    from vantage.viewpoints import Viewpoint

    run_dir = tmp_path / "run"
    shutil.copytree(tiny_run[0], run_dir)  # the demos are recorded: only the renders are new
    cfg = config_from_dict(TRAINED_RANDOMIZED)
    d0 = DemosJob(cfg, str(run_dir)).run()
    view = RenderJob(cfg, str(run_dir), Viewpoint(45, 15)).run()
    for path in (d0, view):
        assert "randomized" in path and info(path).scenery == {"kind": "randomized", "seed": TINY["demos"]["seed"]}
    fixed_d0 = DemosJob(config_from_dict(TINY), str(run_dir)).run()
    assert fixed_d0 != d0 and info(fixed_d0).scenery is None  # the fixed arena's D0 is the one it always was


def test_the_check_line_says_where_the_run_trains_and_is_evaluated_in_randomized_scenery(tmp_path, capsys):
    import yaml

    from vantage.cli.main import main

    both = {**TRAINED_RANDOMIZED, "evaluation": {**TINY["evaluation"], "scenery": "randomized"}}
    for config, said in ((TINY, None), (TRAINED_RANDOMIZED, "(trained in randomized scenery)"),
                         (both, "(trained in randomized scenery, evaluated in randomized scenery)")):  # fmt: skip
        path = tmp_path / "run.yaml"
        path.write_text(yaml.safe_dump(config))
        assert main(["run", str(path), "--check"]) == 0
        line = capsys.readouterr().out.splitlines()[0]
        assert ("randomized" not in line) if said is None else (said in line), line
