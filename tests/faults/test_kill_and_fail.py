"""A run survives kills at random moments, failing jobs and dying workers; a failed write leaves nothing."""

from __future__ import annotations

import collections
import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from run_records import TINY, done_work, finals, observed
from vantage.errors import VantageError
from vantage.pipeline.config import config_from_dict
from vantage.pipeline.run import run_pipeline
from vantage.pipeline.run_results import RunResults, load_results

pytestmark = pytest.mark.slow

KILLS = 10


def run_state(out: Path) -> str | None:
    """The state ``run.json`` records (``None`` before the run has written it)."""
    state = out / "run.json"
    return json.loads(state.read_text())["state"] if state.exists() else None


@pytest.fixture
def uninterrupted(tiny_run) -> RunResults:
    """The results of the shared tiny run, never interrupted."""
    return tiny_run[1]


@pytest.mark.e2e  # a minute or more: make test-e2e and CI run it, make test leaves it out
def test_sigkill_at_ten_random_moments_resumes_to_the_same_results(uninterrupted, tmp_path: Path) -> None:
    config = tmp_path / "tiny.yaml"
    config.write_text(yaml.safe_dump(TINY))
    out = tmp_path / "run"
    command = [sys.executable, "-m", "vantage.cli.main", "run", str(config), "--out", str(out)]
    moments = np.random.default_rng(0).uniform(2.0, 20.0, size=KILLS)  # seconds into each sitting
    killed = 0
    for moment in moments:
        resume = ["--resume"] if (out / "run.json").exists() else []
        proc = subprocess.Popen([*command, *resume], start_new_session=True, stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE)  # fmt: skip
        deadline = time.monotonic() + moment
        while proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        if proc.poll() is not None:  # it finished (or failed) before its moment came
            assert proc.returncode == 0, proc.stderr.read().decode()[-2000:]
            break
        os.killpg(proc.pid, signal.SIGKILL)  # the run and its worker processes
        proc.wait()
        if run_state(out) == "finished":  # the kill landed after the run had recorded its end
            break
        killed += 1
        work = done_work(out)
        assert not work or max(work.values()) == 1, "a sitting redid work an earlier one had finished"
    assert killed >= 3, f"only {killed} kills landed before the run finished: the moments are too late"
    if not (out / "results.json").exists() or killed == KILLS:
        final = subprocess.run([*command, "--resume"], capture_output=True, text=True)
        assert final.returncode == 0, final.stderr[-2000:]
    results = load_results(out)
    assert observed(results) == observed(uninterrupted) and finals(results) == finals(uninterrupted)
    work = done_work(out)
    assert max(work.values()) == 1, "a piece of work was done twice"
    assert collections.Counter(kind for kind, _ in work)["finetune"] == 3
    *killed_sittings, finished = results.sittings  # every killed sitting is kept, with no end
    assert 1 <= len(killed_sittings) <= killed and all(s["finished"] is None for s in killed_sittings)
    assert killed_sittings[0]["started"] <= finished["started"]
    assert finished["wall_seconds"] == results.wall_seconds > 0
    assert json.loads((out / "run.json").read_text())["sittings"] == results.sittings


@pytest.mark.e2e  # 15 s or more on 2 cores: make test-e2e and CI run it, make test leaves it out
def test_a_job_that_raises_is_marked_failed_and_the_run_finishes(uninterrupted, tmp_path, monkeypatch) -> None:
    from vantage.pipeline import jobs

    real = jobs.CandidateJob.run
    bad_view = uninterrupted.strategies[0].trials[1].views[0]

    def fails_at_one_view(self):
        if tuple(self.views[0].as_list()) == bad_view:
            raise RuntimeError("injected fault")
        return real(self)

    monkeypatch.setattr(jobs.CandidateJob, "run", fails_at_one_view)
    cfg = config_from_dict({**TINY, "execution": {"executor": "local", "workers": 1}})  # in-process: sees the patch
    results = run_pipeline(cfg, tmp_path / "run", progress=False)
    states = [t.state for t in results.strategies[0].trials]
    assert states.count("failed") == 1 and states.count("done") == 2
    assert results.strategies[0].final is not None and (tmp_path / "run" / "report" / "report.html").exists()


def test_every_job_of_a_round_failing_stops_the_run_with_one_line(tmp_path, monkeypatch) -> None:
    from vantage.pipeline import jobs

    def always_fails(self):
        raise RuntimeError("injected fault")

    monkeypatch.setattr(jobs.CandidateJob, "run", always_fails)
    cfg = config_from_dict({**TINY, "execution": {"executor": "local", "workers": 1}})
    with pytest.raises(VantageError, match=r"every job of round 1 failed; the first: RuntimeError: injected fault$"):
        run_pipeline(cfg, tmp_path / "run", progress=False)


def no_space(*args, **kwargs):
    raise OSError(errno.ENOSPC, "No space left on device")


def test_a_full_disk_while_writing_leaves_no_file_that_looks_complete(lift_raw, lift_default, tmp_path, monkeypatch):
    import h5py
    import torch

    from vantage.data.render import render_dataset
    from vantage.fileio import write_sealed_json
    from vantage.training import train
    from vantage.viewpoints import Viewpoint

    with monkeypatch.context() as patch:
        patch.setattr(Path, "write_text", no_space)
        with pytest.raises(VantageError, match=r"cannot write .*eval.json: No space left on device: free some space"):
            write_sealed_json(tmp_path / "eval.json", {"successes": 1, "trials": 1})
    with monkeypatch.context() as patch:
        patch.setattr(h5py.Group, "create_dataset", no_space)
        with pytest.raises(VantageError, match=r"cannot write .*view.hdf5: No space left on device"):
            render_dataset(lift_raw, Viewpoint(30, 0), tmp_path / "view.hdf5", size=16, progress=False)
    with monkeypatch.context() as patch:
        patch.setattr(torch, "save", no_space)
        with pytest.raises(VantageError, match=r"cannot write .*pi0: No space left on device"):
            tiny = {"batch_size": 8, "feature_dim": 16, "keypoints": 8, "actor_layers": (32, 32), "steps": 2}
            train("bc", "cpu", [lift_default], tmp_path / "pi0", overrides={**tiny, "crop": None}, progress=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == [], "a failed write left a file behind"
