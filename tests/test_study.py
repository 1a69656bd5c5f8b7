import json
import os
import signal
import sqlite3
import subprocess
import sys
import textwrap

import pytest
import torch

from vantage.errors import VantageError
from vantage.optim.strategies import StrategyConfig
from vantage.sim.tasks import get_task
from vantage.study import RigConfig, Study, StudyConfig


@pytest.fixture(autouse=True, scope="module")
def _one_torch_thread():
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(previous)


def _config(**optimizer) -> StudyConfig:
    opt = {"q": 2, "n_init": 2, "seed": 0, **optimizer}
    return StudyConfig(task="Lift", rig=RigConfig.from_rig(get_task("Lift").rig), optimizer=StrategyConfig(**opt))


def _composite_config(**optimizer) -> StudyConfig:
    """A study of the composite model, whose results are told per view at three objective views."""
    opt = {"q": 2, "n_init": 2, "seed": 0, "model": "composite", **optimizer}
    rig = RigConfig.from_rig(get_task("Lift").rig)
    views = ((0.0, 0.0), (30.0, 15.0), (-45.0, 0.0))
    return StudyConfig(task="Lift", rig=rig, optimizer=StrategyConfig(**opt), objective_views=views)


def _dump(path) -> list[str]:
    conn = sqlite3.connect(path)
    try:
        return list(conn.iterdump())
    finally:
        conn.close()


def _state(path) -> list[tuple]:
    conn = sqlite3.connect(path)
    try:
        rows = conn.execute(
            "SELECT s.id, s.h, s.v, s.strategy, s.round, s.grp, s.state, o.successes, o.trials "
            "FROM suggestions s LEFT JOIN observations o ON o.suggestion_id = s.id ORDER BY s.id"
        ).fetchall()
        snaps = conn.execute("SELECT round, n_obs, data FROM snapshots ORDER BY id").fetchall()
        context = conn.execute("SELECT * FROM suggestion_context ORDER BY suggestion_id, position").fetchall()
        return rows + snaps + context
    finally:
        conn.close()


@pytest.fixture
def store(tmp_path):
    path = tmp_path / "s.db"
    Study.create(path, _config()).close()
    return path


def test_create_stores_a_validated_config_and_refuses_to_overwrite(store):
    with Study.open(store, write=False) as study:
        assert study.config == _config()
        assert study.trials() == []
    with pytest.raises(VantageError, match="already exists"):
        Study.create(store, _config())
    conn = sqlite3.connect(store)
    assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    conn.close()


def test_suggest_observe_and_reopen_continue_identically(tmp_path):
    a, b = tmp_path / "a.db", tmp_path / "b.db"
    for path in (a, b):
        Study.create(path, _config()).close()
    with Study.open(a) as study:  # one session
        first = study.suggest()
        for t in first:
            study.observe(t.id, 10 + t.id, 40)
        second_a = study.suggest()
    with Study.open(b) as study:  # the same, with a reopen in between
        for t in study.suggest():
            study.observe(t.id, 10 + t.id, 40)
    with Study.open(b) as study:
        second_b = study.suggest()
    assert [t.view for t in first] == [t.view for t in Study.open(b, write=False).trials()[:2]]
    assert [t.view for t in second_a] == [t.view for t in second_b]
    assert _state(a) == _state(b)
    assert len(Study.open(a, write=False).snapshots()) == 1


def test_pending_views_make_consecutive_asks_differ(store):
    with Study.open(store) as study:
        for t in study.suggest():
            study.observe(t.id, 5 * t.id, 20)
        one = study.suggest()
        two = study.suggest()
    assert {t.state for t in one + two} == {"pending"}
    assert not {t.view for t in one} & {t.view for t in two}
    assert [t.round for t in one + two] == [2, 2, 3, 3]


@pytest.mark.parametrize(
    ("row", "match"),
    [
        ({"id": 99, "successes": 1, "trials": 2}, "unknown suggestion id 99"),
        ({"id": 1, "successes": 3, "trials": 2}, "successes = 3 > trials = 2"),
        ({"id": 1, "successes": -1, "trials": 2}, "negative"),
        ({"id": 1, "successes": float("nan"), "trials": 2}, "not a whole number"),
        ({"id": 1, "successes": "nan", "trials": 2}, "not a whole number"),
        ({"id": 1, "successes": 1.5, "trials": 2}, "not a whole number"),
        ({"id": 1, "successes": 0, "trials": 0}, "at least one trial"),
        ({"view": [100, 0], "successes": 1, "trials": 2}, "outside"),
        ({"id": 1, "successes": 1, "trials": 2, "extra": 1}, "unknown field"),
    ],
)
def test_bad_observations_write_nothing(store, row, match):
    with Study.open(store) as study:
        study.suggest()
    before = _dump(store)
    with Study.open(store) as study, pytest.raises(VantageError, match=match):
        study.observe_many([{"id": 2, "successes": 1, "trials": 2}, row])  # the good row is not written either
    assert _dump(store) == before


def test_repeat_observation_is_idempotent_but_a_change_is_refused(store):
    with Study.open(store) as study:
        (t1, _) = study.suggest()
        study.observe(t1.id, 3, 10)
        assert study.observe(t1.id, 3, 10) == []
        before = _dump(store)
        with pytest.raises(VantageError, match="already has 3/10"):
            study.observe(t1.id, 4, 10)
    assert _dump(store) == before


def test_fail_manual_view_best_and_stopping(store):
    with Study.open(store) as study:
        t1, t2 = study.suggest()
        study.observe(t1.id, 4, 10)
        assert study.fail(t2.id).state == "failed"
        with pytest.raises(VantageError, match="marked failed"):
            study.observe(t2.id, 1, 10)
        (manual,) = study.observe_many([{"view": "-30,15", "successes": 9, "trials": 10}])
        assert manual.strategy == "manual" and manual.state == "done"
        assert study.best().id == manual.id
        stop = study.stopping()
        assert stop.completed_rounds == 1 and not stop.stop
        assert study.strategy().n_suggested == 2  # manual views are data, not suggestions


def test_vr_results_apply_to_the_whole_group(tmp_path):
    path = tmp_path / "vr.db"
    with Study.create(path, _config(strategy="vr", vr_views=3)) as study:
        group = study.suggest()
        assert len(group) == 3 and len({t.group for t in group}) == 1
        study.observe(group[1].id, 7, 10)
        assert {(t.state, t.successes) for t in study.trials()} == {("done", 7)}
        assert study.stopping().rule != "budget"  # another ask is another random set
    with Study.create(tmp_path / "grid_set.db", _config(strategy="grid_set", vr_views=3)) as study:
        group = study.suggest()
        assert not study.stopping().stop  # its one fine-tune's result is not in yet
        study.observe(group[0].id, 7, 10)
        assert study.stopping().rule == "budget"  # asked again it would give the same views


def test_a_strategy_with_a_fixed_budget_says_it_is_done_when_it_is_spent(tmp_path):
    with Study.create(tmp_path / "grid.db", _config(strategy="grid", budget=3, q=2)) as study:
        for _ in range(2):
            for t in study.suggest():
                study.observe(t.id, 3, 10)
            assert study.stopping().rule != "budget" or study.strategy().n_suggested == 3
        stop = study.stopping()
        assert stop.stop and stop.rule == "budget" and "nothing left to ask" in stop.message
    with Study.create(tmp_path / "open.db", _config(strategy="random", q=2)) as study:
        for t in study.suggest():
            study.observe(t.id, 3, 10)
        assert study.stopping().rule != "budget"  # a search without a fixed budget is never spent


def test_not_a_study_is_refused_without_writing(tmp_path):
    junk = tmp_path / "junk.db"
    junk.write_bytes(b"this is not sqlite at all" * 10)
    empty = tmp_path / "empty.db"
    empty.write_bytes(b"")
    other = tmp_path / "other.db"
    sqlite3.connect(other).execute("CREATE TABLE t (x)").connection.close()
    for path in (junk, empty, other):
        before = path.read_bytes()
        with pytest.raises(VantageError, match="not a Vantage study"):
            Study.open(path)
        assert path.read_bytes() == before
        assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(path.name)) == [path.name]
    with pytest.raises(VantageError, match="no study at"):
        Study.open(tmp_path / "missing.db")


def test_export_json_and_csv(store, tmp_path):
    with Study.open(store) as study:
        t1, _ = study.suggest()
        study.observe(t1.id, 4, 10)
        study.export(tmp_path / "out.json")
        study.export(tmp_path / "out.csv")
        with pytest.raises(VantageError, match=r"json or \.csv"):
            study.export(tmp_path / "out.txt")
    data = json.loads((tmp_path / "out.json").read_text())
    assert [t["state"] for t in data["trials"]] == ["done", "pending"]
    assert data["best"]["id"] == t1.id and data["best"]["success_rate"] == 0.4
    assert set(data["best"]["camera"]) == {"pos", "quat_wxyz"}
    lines = (tmp_path / "out.csv").read_text().splitlines()
    assert lines[0].startswith("id,h,v,state,strategy,round,group,successes,trials,success_rate,pos_x")
    assert lines[1].split(",")[:4] == [str(t1.id), repr(t1.view.h), repr(t1.view.v), "done"]


_HOLDER = textwrap.dedent(
    """
    import sys, time
    from vantage.study import Study
    study = Study.open(sys.argv[1])
    print("ready", flush=True)
    time.sleep(120)
    """
)


def test_second_writer_is_refused_and_a_killed_writer_leaves_no_stale_lock(store):
    holder = subprocess.Popen([sys.executable, "-c", _HOLDER, str(store)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "ready"
        with pytest.raises(VantageError, match=f"open for writing by another process \\(pid {holder.pid}\\)"):
            Study.open(store)
        with Study.open(store, write=False) as reader:  # readers are not blocked
            assert reader.trials() == []
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    with Study.open(store) as study:  # the kernel dropped the dead writer's lock
        assert len(study.suggest()) == 2
    with Study.open(store), pytest.raises(VantageError, match="open for writing"):
        Study.open(store)  # also within one process


_DRIVER = textwrap.dedent(
    """
    import math, sys
    import torch
    torch.set_num_threads(1)
    from vantage.study import Study
    path, total = sys.argv[1], int(sys.argv[2])
    def f(view):
        return 0.15 + 0.65 * math.exp(-0.5 * (((view.h - 35) / 40) ** 2 + ((view.v - 12) / 22) ** 2))
    with Study.open(path) as study:
        while True:
            trials = study.trials()
            if sum(t.state == "done" for t in trials) >= total:
                break
            pending = [t for t in trials if t.state == "pending"]
            if pending:
                t = pending[0]
                views = study.config.objective_viewpoints()
                if views:  # per view: the fine-tune helps the views near its own
                    near = [f(t.view) * math.exp(-abs(t.view.h - v.h) / 90) for v in views]
                    rows = [{"view": v.as_list(), "successes": round(25 * p), "trials": 25}
                            for v, p in zip(views, near)]
                    study.observe_many([{"id": t.id, "per_view": rows}])
                else:
                    study.observe(t.id, round(50 * f(t.view)), 50)
                print("observed", t.id, flush=True)
            else:
                study.suggest()
                print("suggested", flush=True)
    print("finished", flush=True)
    """
)


def _drive(path, total, kill_after_lines=None):
    proc = subprocess.Popen([sys.executable, "-c", _DRIVER, str(path), str(total)], stdout=subprocess.PIPE, text=True)
    lines = []
    if kill_after_lines is None:
        out, _ = proc.communicate(timeout=300)
        assert proc.returncode == 0
        return out.splitlines()
    while len(lines) < kill_after_lines:
        lines.append(proc.stdout.readline().strip())
    os.kill(proc.pid, signal.SIGKILL)  # right after an observation: the next step is a GP fit + q-UCB
    proc.wait()
    assert proc.returncode == -signal.SIGKILL
    return lines


@pytest.mark.slow
@pytest.mark.parametrize(
    "model", ["scalar", *(pytest.param(m, marks=pytest.mark.e2e) for m in ("composite", "set", "cover"))]
)  # the mechanism in make test, each other model's store in make test-e2e (10 s or more each)
def test_sigkill_mid_study_resumes_with_identical_state(tmp_path, model):
    """``set``: a two-stage vantage_set study killed as its second stage begins (the step that chooses
    the first stage's view and fits the new stage's model); ``cover``: a vantage_cover study killed as
    it chooses its covering set from the search's per-view results."""
    ref, killed = tmp_path / "ref.db", tmp_path / "killed.db"
    config = {
        "scalar": lambda: _config(q=2, n_init=2),
        "composite": lambda: _composite_config(q=2, n_init=2),
        "set": lambda: _config(q=2, n_init=2, strategy="vantage_set", set_size=2, stage_budget=4),
        "cover": lambda: _composite_config(
            q=2, n_init=2, strategy="vantage_cover", set_size=2, stage_budget=4, model="scalar"
        ),
    }[model]()
    total = 5 if model == "cover" else 8  # the cover study: four single-view fine-tunes and the set's
    for path in (ref, killed):
        Study.create(path, config).close()
    assert _drive(ref, total)[-1] == "finished"
    # lines: suggested, observed 1, observed 2, suggested, observed 3, observed 4 → kill during the BO step
    printed = _drive(killed, 8, kill_after_lines=6)
    observed_ids = [int(line.split()[1]) for line in printed if line.startswith("observed")]
    assert observed_ids == [1, 2, 3, 4]
    conn = sqlite3.connect(killed)
    assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    done = {r[0] for r in conn.execute("SELECT suggestion_id FROM observations")}
    conn.close()
    assert set(observed_ids) <= done  # no completed observation is lost
    assert _drive(killed, total)[-1] == "finished"
    assert _state(killed) == _state(ref)
    assert sum(1 for row in _state(ref) if len(row) == 9 and row[6] == "done") == total
    if model == "cover":
        with Study.open(ref, write=False) as study:
            trials = study.trials()
        assert [len(t.context) for t in trials] == [0, 0, 0, 0, 1] and trials[4].view != trials[4].context[0]
    if model == "set":  # the second stage's four suggestions extend the set by the first stage's choice
        with Study.open(ref, write=False) as study:
            trials = study.trials()
        contexts = [t.context for t in trials]
        assert contexts[:4] == [()] * 4 and len(set(contexts[4:])) == 1 and len(contexts[4]) == 1
        first_stage = trials[:4]
        assert contexts[4][0] == max(first_stage, key=lambda t: (t.success_rate, t.trials, -t.id)).view


def test_read_only_study_is_refused_for_writing_but_readable(store):
    os.chmod(store, 0o444)
    try:
        if os.access(store, os.W_OK):  # running as root: permissions do not apply
            pytest.skip("file permissions are not enforced for this user")
        with pytest.raises(VantageError, match="read-only"):
            Study.open(store)
        with Study.open(store, write=False) as study:
            assert study.trials() == []
    finally:
        os.chmod(store, 0o644)


def test_per_view_results_are_stored_with_their_sums(tmp_path):
    path = tmp_path / "p.db"
    config = _config().model_copy(update={"objective_views": ((0.0, 0.0), (30.0, 15.0))})
    with Study.create(path, StudyConfig.model_validate(config.model_dump())) as study:
        (first, _) = study.suggest()
        per_view = [{"view": [30, 15], "successes": 1, "trials": 3}, {"view": [0, 0], "successes": 3, "trials": 3}]
        study.observe_many([{"id": first.id, "per_view": per_view}])
    with Study.open(path, write=False) as study:
        trial = study.trial(first.id)
    assert (trial.successes, trial.trials) == (4, 6)
    assert [(r.view.as_list(), r.successes, r.trials) for r in trial.per_view] == [([0.0, 0.0], 3, 3),
                                                                                   ([30.0, 15.0], 1, 3)]  # fmt: skip


def test_a_version_1_study_is_read_as_it_is_and_upgraded_when_opened_for_writing(store):
    with Study.open(store) as study:
        (first, _) = study.suggest()
        study.observe(first.id, 3, 4)
    conn = sqlite3.connect(store)
    conn.execute("DROP TABLE view_observations")  # the file as version 1 wrote it
    conn.execute("DROP TABLE suggestion_context")
    conn.execute("UPDATE meta SET value = '1' WHERE key = 'schema_version'")
    conn.commit()
    conn.close()
    with Study.open(store, write=False) as study:
        assert study.trial(first.id).successes == 3 and study.trial(first.id).per_view == ()
    with Study.open(store) as study:
        study.suggest()
    conn = sqlite3.connect(store)
    version = conn.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()[0]
    tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    conn.close()
    assert version == "3" and {"view_observations", "suggestion_context"} <= tables


def test_selection_follows_the_rule_and_a_grouped_study_keeps_best_observed(tmp_path):
    counts = [(1, 1), (12, 20), (3, 20), (4, 20)]
    for strategy, expected in (("vantage", "posterior_mean"), ("vr", "best_observed")):
        extra = {"vr_views": 2} if strategy == "vr" else {}
        with Study.create(tmp_path / f"{strategy}.db", _config(strategy=strategy, selection="posterior_mean", q=4,
                                                                n_init=4, **extra)) as study:  # fmt: skip
            for trial, (s, n) in zip(study.suggest(), counts, strict=False):
                if study.trial(trial.id).state == "pending":
                    study.observe(trial.id, s, n)
            trial, estimate, rule = study.selection()
            assert rule == expected and 0 <= estimate <= 1
            assert study.selection("best_observed")[0] == study.best()
