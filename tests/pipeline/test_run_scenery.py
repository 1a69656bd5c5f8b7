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
