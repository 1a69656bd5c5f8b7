"""The search of ``vantage run``: rounds of every strategy's suggestions, fine-tuned and evaluated side by side.

Each strategy's study store (:func:`open_study`) asks its views; the q fine-tunes of a round, of every
strategy at once, go to the executor together (after the round's views are rendered as jobs of their
own, when one of its fine-tunes adds several); a single-view fine-tune that a recorded landscape holds
(``study.recorded``, :mod:`.recorded`) is told from its counts instead, without a job.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

from tqdm import tqdm

from vantage import protocols
from vantage.errors import VantageError
from vantage.execution import Executor
from vantage.pipeline.artifacts import RunDir, content_key
from vantage.pipeline.config import RunConfig, StrategyEntry
from vantage.pipeline.jobs import CandidateJob, RenderJob, base_key, execute, finetune_key
from vantage.pipeline.recorded import RecordedAnswers, landscape_fingerprint
from vantage.policies.base import key_values
from vantage.sim.tasks import get_task
from vantage.study import RigConfig, Study, StudyConfig, Trial
from vantage.viewpoints import Viewpoint


def open_study(run: RunDir, cfg: RunConfig, entry: StrategyEntry) -> Study:
    """The strategy's store; its key covers everything its observations depend on (not the round count).

    ``cfg`` is the entry's own (:meth:`RunConfig.for_entry`): demonstrations per view change every fine-tune.
    """
    optimizer = cfg.strategy_config(entry)
    ev = cfg.evaluation
    objective = ([v.as_list() for v in ev.objective_views()], ev.rollouts, ev.seed, ev.horizon)
    searched = optimizer.model_dump(mode="json", exclude={"selection"})  # the final choice does not change a search
    subset = [] if cfg.demos.per_view is None else [{"demos_per_view": cfg.demos.per_view}]  # old keys stay
    key = content_key(searched, base_key(cfg), objective, key_values(cfg.finetune),
                      *protocols.evaluation_key_parts(ev.scenes), *subset, *ev.scenery_key_parts())  # fmt: skip
    path = run.study(entry.name, key)
    if path.exists():
        return Study.open(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rig = get_task(cfg.task).rig
    config = StudyConfig(task=cfg.task, rig=RigConfig.from_rig(rig), optimizer=optimizer,
                         objective_views=[tuple(v.as_list()) for v in ev.objective_views()])  # fmt: skip
    return Study.create(path, config)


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


def search(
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
        batch = {name: _next_batch(cfg, entry, studies[name]) for name, entry in entries_by_name(cfg).items()}
        jobs: dict[str, CandidateJob] = {}
        owners: dict[str, list[tuple[str, int]]] = {}  # one fine-tune may serve two strategies' trials
        told = 0
        for name, entry in entries_by_name(cfg).items():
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


def entries_by_name(cfg: RunConfig) -> dict[str, StrategyEntry]:
    return {e.name: e for e in cfg.entries()}


def _best_label(studies: dict[str, Study]) -> str:
    parts = []
    for name, study in studies.items():
        best = study.best()
        if best is not None:
            parts.append(f"{name} {best.success_rate:.2f}")
    return ", ".join(parts)
