"""After the search: each strategy's selection made where a recorded landscape stood in for it, then the
final evaluation of π0 and every selection on the same cameras, rollouts and held-out scenes."""

from __future__ import annotations

import math

from tqdm import tqdm

from vantage.errors import VantageError
from vantage.execution import Executor
from vantage.pipeline import results as res
from vantage.pipeline.artifacts import Camera, RunDir, camera_spec
from vantage.pipeline.config import RunConfig
from vantage.pipeline.jobs import CandidateJob, EvaluationJob, execute, finetune_dir, finetune_key
from vantage.pipeline.rounds import entries_by_name, finetune_views, groups_of
from vantage.pipeline.run_results import FinalSummary
from vantage.study import Study, Trial
from vantage.viewpoints import DEFAULT_VIEW, REFERENCE_PATHS, Viewpoint

Choice = tuple[Trial, float, str]  # what Study.selection returns: the trial, its estimate, the rule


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


def final_cameras_with_their_rollouts(cfg: RunConfig) -> list[Camera]:
    """The final cameras the final views' rollout count covers: :func:`final_cameras`, less the default view
    where it has a rollout count of its own and is not among the final views (its own job measures it)."""
    cameras = final_cameras(cfg)
    default_apart = cfg.evaluation.final_default_rollout_count() != cfg.evaluation.final_rollout_count()
    if default_apart and DEFAULT_VIEW not in cfg.evaluation.final_view_list():
        cameras = [c for c in cameras if c != DEFAULT_VIEW]
    return cameras


def selected_views(study: Study, chosen: Choice) -> tuple[Viewpoint, ...]:
    """The views of the fine-tune the study's selection rule chose (``Study.selection``)."""
    return finetune_views(groups_of(study.trials())[chosen[0].group])


def selected_policy(cfg: RunConfig, run: RunDir, study: Study, chosen: Choice | None) -> str | None:
    """The fine-tune of the trial the study's selection rule chose, or None."""
    if chosen is None:
        return None
    return str(finetune_dir(run, cfg, list(selected_views(study, chosen))))


def make_recorded_selections(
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
    for name, entry in entries_by_name(cfg).items():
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


def final_evaluation(
    executor: Executor,
    cfg: RunConfig,
    run: RunDir,
    studies: dict[str, Study],
    choices: dict[str, Choice | None],
    base: str,
    progress: bool,
    plans: dict[str, str] | None = None,
) -> dict[str, FinalSummary | None]:
    """Evaluate π0, each strategy's selection and each camera-plan column's fine-tune (``plans``, by name)
    on every final camera, spread over the executor.

    The default view's row gets its own ``final_default_rollouts`` (a job of its own when that differs
    from the final views' count); the default view among the final views keeps their count, so the
    over-Θ cell weighs every view alike."""
    cameras = final_cameras_with_their_rollouts(cfg)
    rollouts = cfg.evaluation.final_rollout_count()
    default_rollouts = cfg.evaluation.final_default_rollout_count()
    seed = cfg.evaluation.final_scene_seed()
    policies: dict[str, str | None] = {"base": base}
    for name, entry in entries_by_name(cfg).items():
        policies[name] = selected_policy(cfg.for_entry(entry), run, studies[name], choices[name])
    policies.update(plans or {})
    distinct = sorted({p for p in policies.values() if p is not None})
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
