"""Search answers from a recorded landscape (``study.recorded``): the tiny run's own fine-tunes written
as a landscape, then a fresh run that reads them instead of fine-tuning again."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from run_records import TINY
from run_records import finals as _finals
from run_records import observed as _observed
from vantage.errors import VantageError
from vantage.pipeline.artifacts import RunDir
from vantage.pipeline.config import config_from_dict, load_config
from vantage.pipeline.recorded import RecordedAnswers, landscape_fingerprint
from vantage.pipeline.run import run_pipeline
from vantage.pipeline.run_results import RunResults
from vantage.study import Study
from vantage.viewpoints import Viewpoint

ROOT = Path(__file__).resolve().parents[2]


def landscape_of(out: Path, results: RunResults, path: Path, fingerprint: str) -> Path:
    """The run's single-view fine-tunes as a per-view landscape file."""
    with Study.open(out / results.strategies[0].store, write=False) as study:
        trials = study.trials()
    views = [
        {
            "view": t.view.as_list(),
            "successes": t.successes,
            "trials": t.trials,
            "per_view": [{"view": r.view.as_list(), "successes": r.successes, "trials": r.trials} for r in t.per_view],
        }
        for t in trials
    ]
    data = {"format": "vantage-landscape", "version": 2, "fingerprint": fingerprint, "task": "Lift", "views": views}
    path.write_text(json.dumps(data))
    return path


@pytest.mark.slow
@pytest.mark.e2e  # a minute or more: make test-e2e and CI run it, make test leaves it out
def test_a_recorded_run_observes_what_the_live_run_did_without_its_search_fine_tunes(tiny_run, tmp_path) -> None:
    """Same observations, same final tables; of the search, only the selected fine-tune is made (and
    not evaluated on the objective again); a column with its own demos per view runs live."""
    out, live = tiny_run
    file = landscape_of(out, live, tmp_path / "landscape.json", landscape_fingerprint(config_from_dict(TINY)))
    compare = [{"name": "vantage", "strategy": "vantage"},
               {"name": "half", "strategy": "vantage", "demos_per_view": 1}]  # fmt: skip
    cfg = config_from_dict({**TINY, "study": {**TINY["study"], "recorded": str(file)}, "compare": compare})
    replayed = run_pipeline(cfg, tmp_path / "run", progress=False)
    vantage, half = replayed.strategies
    assert _observed(replayed)[:3] == _observed(live)
    assert _finals(replayed)[:2] == _finals(live)  # π0's and the selection's final evaluations
    finetunes = [w for w in RunDir(tmp_path / "run").work() if w["kind"] == "finetune"]
    assert len(finetunes) == 1 + 3  # vantage's selection, then half's whole search
    assert vantage.budget.finetunes == 3 and vantage.budget.recorded == 2
    assert half.budget.recorded == 0 and all((tmp_path / "run" / t.policy).is_dir() for t in half.trials)
    assert (tmp_path / "run" / vantage.best.policy).is_dir()


@pytest.mark.slow
def test_a_landscape_of_other_settings_is_refused_in_one_line(tiny_run, tmp_path) -> None:
    out, live = tiny_run
    cfg = config_from_dict(TINY)
    file = landscape_of(out, live, tmp_path / "other.json", "0" * 16)
    with pytest.raises(VantageError, match="recorded under other settings"):
        RecordedAnswers.load(file, cfg)
    file.write_text(json.dumps({"format": "vantage-landscape", "version": 1, "views": []}))
    with pytest.raises(VantageError, match=r"has no per-view counts \(version 2 needed\)"):
        RecordedAnswers.load(file, cfg)
    with pytest.raises(VantageError, match="cannot read it"):
        RecordedAnswers.load(tmp_path / "missing.json", cfg)


@pytest.mark.slow
def test_only_a_recorded_single_view_is_answered(tiny_run, tmp_path) -> None:
    out, live = tiny_run
    cfg = config_from_dict(TINY)
    answers = RecordedAnswers.load(landscape_of(out, live, tmp_path / "l.json", landscape_fingerprint(cfg)), cfg)
    first = Viewpoint(*live.strategies[0].trials[0].views[0])
    answer = answers.answer((first,))
    assert answer is not None and answer["policy"] is None
    assert (answer["successes"], answer["trials"]) == (live.strategies[0].trials[0].successes, 2)
    assert answers.answer((first, first)) is None  # a set's fine-tune is not a single view's
    assert answers.answer((Viewpoint(-89.0, 1.0),)) is None


def test_check_refuses_a_landscape_recorded_under_other_settings(tmp_path, monkeypatch, capsys) -> None:
    """`vantage run --check`: the K-view config's landscape under a config with another fine-tune length
    is refused in one line with exit code 2 (the config itself passes: the parametrized test below)."""
    import yaml

    from vantage.cli.main import main

    monkeypatch.chdir(ROOT)  # the config names its π0 and landscape from the repository's root
    data = yaml.safe_load((ROOT / "configs" / "lift_cpu_sets.yaml").read_text())
    data["finetune"] = {"epochs": 4}
    other = tmp_path / "other.yaml"
    other.write_text(yaml.safe_dump(data))
    capsys.readouterr()
    assert main(["run", str(other), "--check"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "recorded under other settings" in err


#: the shipped configs whose searches read a recorded landscape
RECORDING_CONFIGS = sorted(p for p in (ROOT / "configs").rglob("*.yaml") if load_config(p).study.recorded)


def test_the_task_tables_and_the_k_view_config_read_their_recorded_landscapes() -> None:
    configs = {ROOT / "configs" / f"{name}.yaml" for name in ("can_cpu_table1", "square_cpu_table1", "lift_cpu_sets")}
    assert configs <= set(RECORDING_CONFIGS)


@pytest.mark.parametrize("path", RECORDING_CONFIGS, ids=lambda p: p.stem)
def test_a_shipped_configs_recorded_landscape_has_its_fingerprint(path: Path, monkeypatch) -> None:
    """`vantage run --check` reads the landscape a shipped config names and finds it recorded under the
    config's own settings (a changed setting would make every count a wrong answer)."""
    from vantage.cli.main import main

    monkeypatch.chdir(ROOT)  # configs name their π0 and landscape from the repository's root
    assert main(["run", str(path.relative_to(ROOT)), "--check"]) == 0


def test_a_budget_counts_the_work_of_the_fine_tunes_made_here_only(tmp_path) -> None:
    """Of two single-view fine-tunes, one made here and one answered from the landscape: the minutes are
    the made one's render, training and run evaluations; the recorded view's render (made for another
    column) and a later measurement of the made policy (``measure``) are not its cost."""
    from vantage.pipeline.assembly import strategy_budget
    from vantage.pipeline.jobs import finetune_dir
    from vantage.study.records import Trial

    cfg, run = config_from_dict(TINY), RunDir(tmp_path)
    made, recorded = Viewpoint(45.0, 15.0), Viewpoint(-45.0, 15.0)
    groups = {g: [Trial(g, v, "vantage", 1, g, "done", 1, 2)] for g, v in ((1, made), (2, recorded))}
    policy = finetune_dir(run, cfg, [made])
    policy.mkdir(parents=True)  # the recorded one has no folder: its counts came from the file
    for kind, key, seconds, extra in [
        ("render", f"d0/{run.render('', made).name}", 60, {}),
        ("render", f"d0/{run.render('', recorded).name}", 600, {}),
        ("finetune", policy.name.removeprefix("ft-"), 120, {}),
        ("evaluate", "e1", 30, {"policy": policy.name}),
        ("measure", "e2", 600, {"policy": policy.name}),
        ("evaluate", "e3", 600, {"policy": "ft-someone-else"}),
    ]:
        run.log_work(kind, key, seconds, **extra)
    budget = strategy_budget(cfg, run, groups, run.work(), d0_demos=2)
    assert (budget.finetunes, budget.recorded, budget.views, budget.demos) == (2, 1, 2, 4)
    assert budget.cpu_minutes == round((60 + 120 + 30) / 60, 1)


@pytest.mark.slow
def test_a_measurement_after_the_run_is_logged_apart_from_the_runs_evaluations(tiny_run, tmp_path) -> None:
    """A later measurement with the run's keyed evaluation (``work_kind="measure"``, as
    ``experiments/default_view`` runs it) is logged as ``measure``, which no budget counts, and is
    found again by key."""
    import shutil

    from vantage.pipeline.jobs import EvaluationJob, execute
    from vantage.viewpoints import DEFAULT_VIEW

    out = tmp_path / "run"
    shutil.copytree(tiny_run[0], out)
    policy = str(out / tiny_run[1].strategies[0].best.policy)
    job = EvaluationJob(config_from_dict(TINY), str(out), policy, (DEFAULT_VIEW,), 3, 7, work_kind="measure")
    first = execute(job)
    lines = RunDir(out).work()
    assert lines[-1]["kind"] == "measure" and lines[-1]["policy"] == Path(policy).name
    assert execute(job) == first and len(RunDir(out).work()) == len(lines)
