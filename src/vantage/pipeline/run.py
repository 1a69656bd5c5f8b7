"""``vantage run``: the paper's pipeline from one config, resumable after a kill at any point.

Data flows one way: demos → D0 → π0 → for each strategy, rounds of {θ → Dθ → π_θ → success over
the objective's views} told to that strategy's study store → best observed π_θ per strategy →
final evaluation (default view, final views, moving paths) of π0 and of each selection → results
and report. The q jobs of a round (of every strategy at once) go to the executor together (after the
round's views are rendered as jobs of their own, when one of its fine-tunes adds several); a
single-view fine-tune that a recorded landscape holds (``study.recorded``, :mod:`.recorded`) is told
from its counts instead, and made only if it becomes a final choice.

Durability: the study stores hold every suggestion and observation (SQLite, one transaction per
change) and every job's artifact is found by its key, so ``--resume`` after ``kill -9`` re-runs
only the jobs whose artifacts are missing.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import yaml
from tqdm import tqdm

from vantage import protocols
from vantage.errors import VantageError
from vantage.execution import Executor, make_executor
from vantage.fileio import atomic_path, write_json
from vantage.pipeline import results as res
from vantage.pipeline.artifacts import Camera, RunDir, camera_spec, content_key
from vantage.pipeline.config import RunConfig, StrategyEntry
from vantage.pipeline.jobs import (
    BaseJob,
    CandidateJob,
    DemosJob,
    EvaluationJob,
    RenderJob,
    base_key,
    demos_key,
    execute,
    finetune_dir,
    finetune_key,
)
from vantage.pipeline.recorded import RecordedAnswers, landscape_fingerprint
from vantage.pipeline.run_results import (
    BaseResult,
    EvaluationSummary,
    FinalSummary,
    RunResults,
    StrategyBudget,
    StrategyResult,
    WorkCount,
)
from vantage.policies.base import key_values
from vantage.sim.tasks import get_task
from vantage.study import RigConfig, Study, StudyConfig, Trial
from vantage.viewpoints import DEFAULT_VIEW, REFERENCE_PATHS, Viewpoint

Choice = tuple[Trial, float, str]  # what Study.selection returns: the trial, its estimate, the rule


def run_pipeline(
    cfg: RunConfig, run_dir: str | Path, *, resume: bool = False, recompute_stale: bool = False, progress: bool = True
) -> RunResults:
    """Run (or resume) the study of ``cfg`` in ``run_dir``; returns its results (also written to results.json).

    A folder whose artifacts an older protocol of the code made (:mod:`vantage.protocols`) is refused
    on ``resume`` unless ``recompute_stale``: then those artifacts' keys no longer match, and they are
    made again; nothing stale enters the results.
    """
    run = RunDir(run_dir)
    recorded = preflight(cfg)
    started_at, sittings = _start(run, cfg, resume, recompute_stale)
    t0 = time.perf_counter()
    with make_executor(cfg.execution) as executor:
        workers = cfg.execution.workers if cfg.execution.executor == "local" else 1
        d0 = run_single(executor, DemosJob(cfg, str(run.root), workers=workers), "demonstrations + D0", progress)
        base = run_single(executor, BaseJob(cfg, str(run.root), d0), "π0", progress)
        studies = {e.name: _open_study(run, cfg.for_entry(e), e) for e in cfg.entries()}
        try:
            _search(executor, cfg, run, studies, base, d0, progress, recorded)
            # each strategy's final choice, made once (a posterior-mean choice fits a GP)
            choices = {e.name: studies[e.name].selection(cfg.strategy_config(e).selection) for e in cfg.entries()}
            _make_recorded_selections(executor, cfg, run, studies, choices, base, d0, progress)
            finals = _final_evaluation(executor, cfg, run, studies, choices, base, progress)
            results = _results(cfg, run, studies, choices, base, finals, started_at)
        finally:
            for study in studies.values():
                study.close()
    results.wall_seconds = round(time.perf_counter() - t0, 1)
    sittings[-1].update(finished=_now(), wall_seconds=results.wall_seconds)
    results.sittings = sittings
    write_json(run.results, results.as_json())
    from vantage.report import write_report  # matplotlib only where a report is written

    report = write_report(results, run.root)
    finished = {"state": "finished", "started": started_at, "finished": _now(), "report": str(report)}
    write_json(run.state, {**finished, "sittings": sittings, "protocols": protocols.current()})
    return results


# ---------------------------------------------------------------------------------------------- set-up


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def preflight(cfg: RunConfig) -> RecordedAnswers | None:
    """Checks that need the file system, before any work starts; returns the recorded answers, if any
    (their file read, and checked to hold this run's counts)."""
    if cfg.demos.source and not Path(cfg.demos.source).is_file():
        raise VantageError(f"demos.source {cfg.demos.source}: no such file: give a robomimic HDF5 dataset")
    if cfg.policy.checkpoint:
        check_checkpoint_fits(cfg)
    return RecordedAnswers.load(cfg.study.recorded, cfg) if cfg.study.recorded else None


def check_checkpoint_fits(cfg: RunConfig) -> None:
    """A given π0 must have seen the images the run will draw: its image size and render profile."""
    from vantage.policies.base import ObsSpec
    from vantage.training import read_checkpoint

    if not Path(cfg.policy.checkpoint).is_dir():
        raise VantageError(
            f"policy.checkpoint {cfg.policy.checkpoint}: no such folder (a relative path is read from the current "
            "directory): run from the folder the config expects, or give an absolute path"
        )
    spec = ObsSpec.from_dict(read_checkpoint(cfg.policy.checkpoint).meta["spec"])
    size, profile = spec.image_size, spec.render_profile
    if (size, profile) != (cfg.image_size, cfg.render_profile):
        raise VantageError(
            f"policy.checkpoint {cfg.policy.checkpoint} was trained on {size} px images of render profile "
            f"{profile!r}, the run draws {cfg.image_size} px {cfg.render_profile!r}: set image_size: {size} and "
            f"render_profile: {profile}"
        )


def _start(run: RunDir, cfg: RunConfig, resume: bool, recompute_stale: bool) -> tuple[str, list[dict[str, Any]]]:
    """Claim ``run`` for this config: a new folder, or (with ``resume``) a run started before.

    Returns when the run first started and its sittings so far, this one last: each sitting is
    ``{"started", "finished", "wall_seconds"}``, and one that was killed keeps ``finished: None``.
    """
    if run.state.exists() and not resume:
        raise VantageError(f"{run.root} holds a run already: pass --resume to continue it, or choose another --out")
    if not run.state.exists() and run.root.exists() and any(run.root.iterdir()):
        if not run.holds_only_artifacts():
            raise VantageError(f"{run.root} is not empty and holds no run: choose an empty or new --out folder")
        if not resume:  # jobs of this config run outside a run (benchmarks/lift_landscape.py): keyed, so reusable
            raise VantageError(
                f"{run.root} holds jobs' artifacts but no run: pass --resume to reuse them, or choose another --out"
            )
    run.root.mkdir(parents=True, exist_ok=True)
    started = _now()
    sittings: list[dict[str, Any]] = []
    if run.state.exists():
        state = json.loads(run.state.read_text())
        started = state.get("started", started)
        sittings = list(state.get("sittings", []))
        stale = protocols.stale(state.get("protocols"))
        if stale and not recompute_stale:
            kinds = ", ".join(f"{kind} (made with protocol {old}, now {new})" for kind, (old, new) in stale.items())
            raise VantageError(
                f"{run.root} holds artifacts an older version of the code made: {kinds}; "
                "pass --recompute-stale to make them again, or choose another --out"
            )
        if run.config.exists() and yaml.safe_load(run.config.read_text()) != cfg.model_dump(mode="json"):
            print(f"note: the config differs from {run.config.name}: finished work with the same inputs is reused",
                  file=sys.stderr)  # fmt: skip
    with atomic_path(run.config) as tmp:
        tmp.write_text(yaml.safe_dump(cfg.model_dump(mode="json"), sort_keys=False))
    sittings.append({"started": _now(), "finished": None, "wall_seconds": None})
    write_json(
        run.state, {"state": "running", "started": started, "sittings": sittings, "protocols": protocols.current()}
    )
    return started, sittings


def run_single(executor: Executor, job: Any, label: str, progress: bool = True) -> Any:
    """Run one job through the executor; its failure is a VantageError naming ``label``."""
    bar = tqdm(total=1, desc=label, unit="job", disable=not progress)
    (outcome,) = list(executor.run(execute, [job]))
    bar.update(1)
    bar.close()
    if not outcome.ok:
        raise VantageError(f"{label} failed: {outcome.error}")
    return outcome.value


def _open_study(run: RunDir, cfg: RunConfig, entry: StrategyEntry) -> Study:
    """The strategy's store; its key covers everything its observations depend on (not the round count).

    ``cfg`` is the entry's own (:meth:`RunConfig.for_entry`): demonstrations per view change every fine-tune.
    """
    optimizer = cfg.strategy_config(entry)
    ev = cfg.evaluation
    objective = ([v.as_list() for v in ev.objective_views()], ev.rollouts, ev.seed, ev.horizon)
    searched = optimizer.model_dump(mode="json", exclude={"selection"})  # the final choice does not change a search
    subset = [] if cfg.demos.per_view is None else [{"demos_per_view": cfg.demos.per_view}]  # old keys stay
    key = content_key(searched, base_key(cfg), objective, key_values(cfg.finetune),
                      *protocols.evaluation_key_parts(ev.scenes), *subset)  # fmt: skip
    path = run.study(entry.name, key)
    if path.exists():
        return Study.open(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rig = get_task(cfg.task).rig
    config = StudyConfig(task=cfg.task, rig=RigConfig.from_rig(rig), optimizer=optimizer,
                         objective_views=[tuple(v.as_list()) for v in ev.objective_views()])  # fmt: skip
    return Study.create(path, config)


# ---------------------------------------------------------------------------------------------- search


def groups_of(trials: Sequence[Trial], state: str | None = None) -> dict[int, list[Trial]]:
    """Trials by fine-tune group (one view each, except VR), optionally only those in ``state``."""
    out: dict[int, list[Trial]] = {}
    for t in trials:
        if state is None or t.state == state:
            out.setdefault(t.group, []).append(t)
    return out


def finetune_views(members: Sequence[Trial]) -> tuple[Viewpoint, ...]:
    """The views a group's fine-tune adds to D0: the set it extends (a set strategy's S), then its own."""
    return (*members[0].context, *(t.view for t in members))


def _rounds_started(study: Study) -> int:
    return len({t.round for t in study.trials() if t.round > 0})


def _next_batch(cfg: RunConfig, entry: StrategyEntry, study: Study) -> dict[int, list[Trial]]:
    """Pending fine-tunes of a strategy: left over from a killed run, or a new round's suggestions."""
    pending = groups_of(study.trials(), "pending")
    started = _rounds_started(study)
    if not pending and started < cfg.rounds_of(entry):
        study.suggest(cfg.batch_size(entry, started))
        pending = groups_of(study.trials(), "pending")
    return pending


def _answers_for(cfg: RunConfig, recorded: RecordedAnswers | None) -> dict[str, RecordedAnswers | None]:
    """Each strategy's recorded answers: the run's, for an entry whose own settings (its demonstrations
    per view) still have the landscape's fingerprint; None where its fine-tunes must run."""
    if recorded is None:
        return {e.name: None for e in cfg.entries()}
    wanted = landscape_fingerprint(cfg)
    return {e.name: recorded if landscape_fingerprint(cfg.for_entry(e)) == wanted else None for e in cfg.entries()}


def _live_groups(
    cfg: RunConfig,
    entry: StrategyEntry,
    study: Study,
    groups: dict[int, list[Trial]],
    answers: RecordedAnswers | None,
) -> tuple[list[list[Trial]], int]:
    """The groups of ``groups`` that need a job, and how many were told from ``answers`` instead: a
    round told whole is followed by the strategy's next round, so its first job joins this batch."""
    told = 0
    while answers is not None and groups:
        live = []
        for members in groups.values():
            answer = answers.answer(finetune_views(members))
            if answer is None:
                live.append(members)
            else:
                study.observe_many([_observation(study, members[0].id, answer)])
                told += 1
        if live:
            return live, told
        groups = _next_batch(cfg, entry, study)
    return list(groups.values()), told


def _search(
    executor: Executor,
    cfg: RunConfig,
    run: RunDir,
    studies: dict[str, Study],
    base: str,
    d0: str,
    progress: bool,
    recorded: RecordedAnswers | None = None,
) -> None:
    """Rounds until every strategy has used its budget; each round's jobs of all strategies run together.

    A fine-tune that ``recorded`` holds is told at once from its counts, without a job."""
    answers = _answers_for(cfg, recorded)
    round_no = 0
    while True:
        batch = {name: _next_batch(cfg, entry, studies[name]) for name, entry in _by_name(cfg).items()}
        jobs: dict[str, CandidateJob] = {}
        owners: dict[str, list[tuple[str, int]]] = {}  # one fine-tune may serve two strategies' trials
        told = 0
        for name, entry in _by_name(cfg).items():
            entry_cfg = cfg.for_entry(entry)
            live, answered = _live_groups(cfg, entry, studies[name], batch[name], answers[name])
            told += answered
            for members in live:
                views = finetune_views(members)
                key = finetune_key(entry_cfg, list(views))
                jobs.setdefault(key, CandidateJob(entry_cfg, str(run.root), base, d0, views))
                owners.setdefault(key, []).append((name, members[0].id))
        if told and recorded is not None:
            tqdm.write(f"{told} fine-tune(s) answered from the recorded landscape {recorded.path}", file=sys.stderr)
        if not jobs:
            return
        round_no += 1
        render_ahead(executor, list(jobs.values()), f"round {round_no}: render Dθ", progress)
        keys = list(jobs)
        bar = tqdm(total=len(keys), desc=f"round {round_no}: fine-tune + evaluate", unit="job", disable=not progress)
        errors = []
        for outcome in executor.run(execute, [jobs[k] for k in keys]):
            for name, trial_id in owners[keys[outcome.index]]:
                if outcome.ok:
                    studies[name].observe_many([_observation(studies[name], trial_id, outcome.value)])
                else:
                    studies[name].fail(trial_id)
            if not outcome.ok:
                errors.append(outcome.error)
                tqdm.write(f"warning: a fine-tune failed and is marked failed: {outcome.error}", file=sys.stderr)
            bar.update(1)
            bar.set_postfix(best=_best_label(studies))
        bar.close()
        if len(errors) == len(keys):
            raise VantageError(f"every job of round {round_no} failed; the first: {errors[0]}")


def renders_ahead(jobs: Sequence[CandidateJob]) -> list[RenderJob]:
    """The renders to run as jobs of their own before ``jobs``: every view of the batch (once per view and
    number of demonstrations) when one of its fine-tunes adds several views (VR-K, a set strategy's
    S ∪ {θ}), which would otherwise render them one after another while the other workers wait; none
    when each fine-tune adds one view (each job renders its own, the jobs side by side)."""
    if all(len(job.views) < 2 for job in jobs):
        return []
    renders: dict[tuple[Viewpoint, int | None], RenderJob] = {}
    for job in jobs:
        for view in job.views:
            renders.setdefault((view, job.cfg.demos.per_view), RenderJob(job.cfg, job.run_dir, view))
    return list(renders.values())


def render_ahead(executor: Executor, jobs: Sequence[CandidateJob], label: str, progress: bool = True) -> None:
    """Run :func:`renders_ahead` of ``jobs`` side by side. A render that fails is only warned of here:
    the fine-tune that needs it renders it again and fails with the cause."""
    renders = renders_ahead(jobs)
    if not renders:
        return
    bar = tqdm(total=len(renders), desc=label, unit="view", disable=not progress)
    for outcome in executor.run(execute, renders):
        if not outcome.ok:
            tqdm.write(f"warning: rendering {renders[outcome.index].view} failed: {outcome.error}", file=sys.stderr)
        bar.update(1)
    bar.close()


def _observation(study: Study, trial_id: int, result: dict[str, Any]) -> dict[str, Any]:
    """A candidate's result as the study takes it: per objective view when the study has its views
    (a study made before per-view results takes the sums)."""
    if study.config.objective_views is None:
        return {"id": trial_id, "successes": result["successes"], "trials": result["trials"]}
    per_view = [{"view": r["view"], "successes": r["successes"], "trials": r["trials"]} for r in result["per_view"]]
    return {"id": trial_id, "per_view": per_view}


def _by_name(cfg: RunConfig) -> dict[str, StrategyEntry]:
    return {e.name: e for e in cfg.entries()}


def _best_label(studies: dict[str, Study]) -> str:
    parts = []
    for name, study in studies.items():
        best = study.best()
        if best is not None:
            parts.append(f"{name} {best.success_rate:.2f}")
    return ", ".join(parts)


# ---------------------------------------------------------------------------------------------- final


def final_cameras(cfg: RunConfig) -> list[Camera]:
    """Default view, the final views and (if configured) the six moving paths, without repeats."""
    cameras: list[Camera] = [DEFAULT_VIEW, *cfg.evaluation.final_view_list()]
    if cfg.evaluation.dynamic:
        cameras += list(REFERENCE_PATHS)
    seen: set[str] = set()
    unique = []
    for camera in cameras:
        spec = str(camera_spec(camera))
        if spec not in seen:
            seen.add(spec)
            unique.append(camera)
    return unique


def selected_views(study: Study, chosen: Choice) -> tuple[Viewpoint, ...]:
    """The views of the fine-tune the study's selection rule chose (``Study.selection``)."""
    return finetune_views(groups_of(study.trials())[chosen[0].group])


def selected_policy(cfg: RunConfig, run: RunDir, study: Study, chosen: Choice | None) -> str | None:
    """The fine-tune of the trial the study's selection rule chose, or None."""
    if chosen is None:
        return None
    return str(finetune_dir(run, cfg, list(selected_views(study, chosen))))


def _make_recorded_selections(
    executor: Executor,
    cfg: RunConfig,
    run: RunDir,
    studies: dict[str, Study],
    choices: dict[str, Choice | None],
    base: str,
    d0: str,
    progress: bool,
) -> None:
    """Make the fine-tunes the final choices need that are not on disk (their counts came from a
    recorded landscape); each is the job the landscape recorded, less its objective evaluation."""
    from vantage.training import checkpoint_intact

    jobs: dict[str, CandidateJob] = {}
    for name, entry in _by_name(cfg).items():
        entry_cfg, chosen = cfg.for_entry(entry), choices[name]
        if chosen is None:
            continue
        views = selected_views(studies[name], chosen)
        if not checkpoint_intact(finetune_dir(run, entry_cfg, list(views))):
            key = finetune_key(entry_cfg, list(views))
            jobs.setdefault(key, CandidateJob(entry_cfg, str(run.root), base, d0, views, objective=False))
    if not jobs:
        return
    bar = tqdm(total=len(jobs), desc="fine-tune recorded selections", unit="job", disable=not progress)
    for outcome in executor.run(execute, list(jobs.values())):
        if not outcome.ok:
            raise VantageError(f"fine-tuning a selection failed: {outcome.error}")
        bar.update(1)
    bar.close()


def _final_evaluation(
    executor: Executor,
    cfg: RunConfig,
    run: RunDir,
    studies: dict[str, Study],
    choices: dict[str, Choice | None],
    base: str,
    progress: bool,
) -> dict[str, FinalSummary | None]:
    """Evaluate π0 and each strategy's selection on every final camera, spread over the executor.

    The default view's row gets its own ``final_default_rollouts`` (a job of its own when that differs
    from the final views' count); the default view among the final views keeps their count, so the
    over-Θ cell weighs every view alike."""
    cameras = final_cameras(cfg)
    rollouts = cfg.evaluation.final_rollout_count()
    default_rollouts = cfg.evaluation.final_default_rollout_count()
    seed = cfg.evaluation.final_scene_seed()
    policies: dict[str, str | None] = {"base": base}
    for name, entry in _by_name(cfg).items():
        policies[name] = selected_policy(cfg.for_entry(entry), run, studies[name], choices[name])
    distinct = sorted({p for p in policies.values() if p is not None})
    if default_rollouts != rollouts and DEFAULT_VIEW not in cfg.evaluation.final_view_list():
        cameras = [c for c in cameras if c != DEFAULT_VIEW]  # measured only by its own job below
    chunk = max(1, math.ceil(len(cameras) / max(1, cfg.execution.workers)))
    jobs = [
        EvaluationJob(cfg, str(run.root), policy, tuple(cameras[i : i + chunk]), rollouts, seed)
        for policy in distinct
        for i in range(0, len(cameras), chunk)
    ]
    if default_rollouts != rollouts:
        jobs += [EvaluationJob(cfg, str(run.root), p, (DEFAULT_VIEW,), default_rollouts, seed) for p in distinct]
    records: dict[str, dict[tuple[str, int], dict]] = {p: {} for p in distinct}
    bar = tqdm(total=len(jobs), desc="final evaluation", unit="job", disable=not progress)
    for outcome in executor.run(execute, jobs):
        if not outcome.ok:
            raise VantageError(f"final evaluation failed: {outcome.error}")
        job = jobs[outcome.index]
        for camera, record in zip(job.cameras, outcome.value, strict=True):
            records[job.policy][(str(camera_spec(camera)), job.rollouts)] = record
        bar.update(1)
    bar.close()

    def final_records(policy: str) -> res.FinalRecords:
        by_camera = records[policy]
        views = [by_camera[(str(camera_spec(v)), rollouts)] for v in cfg.evaluation.final_view_list()]
        paths = [by_camera[(str(camera_spec(p)), rollouts)] for p in cameras if not isinstance(p, Viewpoint)]
        return by_camera[(str(camera_spec(DEFAULT_VIEW)), default_rollouts)], views, paths

    scenes = cfg.evaluation.scenes
    finals: dict[str, FinalSummary | None] = {}
    for name, policy in policies.items():
        if policy is None:
            finals[name] = None
            continue
        against = None if name == "base" else final_records(base)
        finals[name] = res.final_summary(*final_records(policy), scenes=scenes, base=against)
    return finals


def _results(
    cfg: RunConfig,
    run: RunDir,
    studies: dict[str, Study],
    choices: dict[str, Choice | None],
    base: str,
    finals: dict[str, FinalSummary | None],
    started_at: str,
) -> RunResults:
    strategies = []
    work = list(run.work())
    d0_demos = _demo_count(run.render(demos_key(cfg), DEFAULT_VIEW))  # read once for every strategy's budget
    for name, entry in _by_name(cfg).items():
        study = studies[name]
        trials = study.trials()
        groups = groups_of(trials)
        entry_cfg = cfg.for_entry(entry)
        policies = {g: run.relative(finetune_dir(run, entry_cfg, list(finetune_views(ms)))) for g, ms in groups.items()}
        records = res.trial_record(trials, policies)
        chosen = choices[name]
        best_id = groups[chosen[0].group][0].id if chosen else None  # a group's record has its first trial's id
        strategies.append(
            StrategyResult(
                name=name,
                strategy=entry.strategy,
                store=run.relative(study.path),
                trials=records,
                best=next((r for r in records if r.id == best_id), None),
                selection=chosen[2] if chosen else None,
                estimate=chosen[1] if chosen else None,
                final=finals.get(name),
                snapshots=study.snapshots(),
                budget=_budget(entry_cfg, run, groups, work, d0_demos),
            )
        )
    ev = cfg.evaluation
    return RunResults(
        name=cfg.name,
        task=cfg.task,
        created=started_at,
        finished=_now(),
        config=cfg.model_dump(mode="json"),
        evaluation=EvaluationSummary(
            views=[v.as_list() for v in ev.objective_views()],
            rollouts=ev.rollouts,
            final_views=[v.as_list() for v in ev.final_view_list()],
            final_rollouts=ev.final_rollout_count(),
            final_default_rollouts=ev.final_default_rollout_count(),
            paths=[p.label() for p in REFERENCE_PATHS] if ev.dynamic else [],
            seed=ev.seed,
            final_seed=ev.final_scene_seed(),
            scenes=ev.scenes,
        ),
        base=BaseResult(policy=run.relative(base), final=finals.get("base")),
        strategies=strategies,
        tables=res.tables(finals.get("base"), strategies),
        work=_work_summary(run),
    )


def _budget(
    cfg: RunConfig, run: RunDir, groups: dict[int, list[Trial]], work: list[dict[str, Any]], d0_demos: int | None
) -> StrategyBudget:
    """A strategy's cost: its fine-tunes, the distinct views they trained on (each a recording session on a
    rig) with their demonstrations, and the CPU minutes the work log holds for the jobs of the fine-tunes
    made here: their renders, training and evaluations. A recorded fine-tune (its counts read from
    ``study.recorded``, no folder here) adds no minutes, even where another column rendered its view."""
    dirs = {finetune_dir(run, cfg, list(finetune_views(ms))): finetune_views(ms) for ms in groups.values()}
    made = {folder: vs for folder, vs in dirs.items() if folder.exists()}  # renamed into place whole
    made_names = {folder.name for folder in made}
    views = {v for vs in dirs.values() for v in vs}
    per_view = cfg.demos.per_view or d0_demos
    renders = {run.render("", v, cfg.demos.per_view).name for vs in made.values() for v in vs}
    seconds = [
        line["seconds"]
        for line in work
        if (line["kind"] == "finetune" and f"ft-{line['key']}" in made_names)
        or (line["kind"] == "evaluate" and line.get("policy") in made_names)
        or (line["kind"] == "render" and line["key"].rsplit("/", 1)[-1] in renders)
    ]
    return StrategyBudget(
        finetunes=len(groups),
        views=len(views),
        demos=None if per_view is None else per_view * len(views),
        cpu_minutes=round(sum(seconds) / 60, 1) if seconds else None,
        recorded=len(dirs) - len(made),
    )


def _demo_count(path: Path) -> int | None:
    from vantage.data.hdf5 import demo_names, open_dataset

    if not path.is_file():
        return None
    with open_dataset(path) as f:
        return len(demo_names(f))


def _work_summary(run: RunDir) -> dict[str, WorkCount]:
    """Jobs actually done (not reused) by kind, with their summed seconds."""
    out: dict[str, WorkCount] = {}
    for line in run.work():
        entry = out.setdefault(line["kind"], WorkCount())
        entry.count += 1
        entry.seconds = round(entry.seconds + line["seconds"], 1)
    return out
