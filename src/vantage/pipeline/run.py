"""``vantage run``: the paper's pipeline from one config, resumable after a kill at any point.

Data flows one way: demos → D0 → π0 → for each strategy, rounds of {θ → Dθ → π_θ → success over
the objective's views} told to that strategy's study store (:mod:`.rounds`) → best observed π_θ per
strategy → each camera-plan column's fine-tune (:mod:`.plan_columns`) → final evaluation (default view,
final views, moving paths) of π0, of each selection and of each plan column (:mod:`.final`) → results
(:mod:`.assembly`) and report. This module claims the run folder and runs those steps in order.

Durability: the study stores hold every suggestion and observation (SQLite, one transaction per
change) and every job's artifact is found by its key, so ``--resume`` after ``kill -9`` re-runs
only the jobs whose artifacts are missing.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

import yaml
from tqdm import tqdm

from vantage import protocols
from vantage.errors import VantageError
from vantage.execution import Executor, make_executor
from vantage.fileio import atomic_path, write_json
from vantage.pipeline.artifacts import RunDir
from vantage.pipeline.assembly import assemble_results, utc_now
from vantage.pipeline.config import RunConfig
from vantage.pipeline.final import final_evaluation, make_recorded_selections
from vantage.pipeline.jobs import BaseJob, DemosJob, execute
from vantage.pipeline.plan_columns import plan_policies
from vantage.pipeline.recorded import RecordedAnswers
from vantage.pipeline.rounds import open_study, search
from vantage.pipeline.run_results import RunResults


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
        studies = {e.name: open_study(run, cfg.for_entry(e), e) for e in cfg.entries()}
        try:
            search(executor, cfg, run, studies, base, d0, progress, recorded)
            # each strategy's final choice, made once (a posterior-mean choice fits a GP)
            choices = {e.name: studies[e.name].selection(cfg.strategy_config(e).selection) for e in cfg.entries()}
            make_recorded_selections(executor, cfg, run, studies, choices, base, d0, progress)
            plans = plan_policies(executor, cfg, run, base, d0, progress)
            finals = final_evaluation(executor, cfg, run, studies, choices, base, progress, plans)
            results = assemble_results(cfg, run, studies, choices, base, finals, started_at, plans)
        finally:
            for study in studies.values():
                study.close()
    results.wall_seconds = round(time.perf_counter() - t0, 1)
    sittings[-1].update(finished=utc_now(), wall_seconds=results.wall_seconds)
    results.sittings = sittings
    write_json(run.results, results.as_json())
    from vantage.report import write_report  # matplotlib only where a report is written

    report = write_report(results, run.root)
    finished = {"state": "finished", "started": started_at, "finished": utc_now(), "report": str(report)}
    write_json(run.state, {**finished, "sittings": sittings, "protocols": protocols.current()})
    return results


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
        if not resume:  # jobs of this config run outside a run (`vantage landscape record`): keyed, so reusable
            raise VantageError(
                f"{run.root} holds jobs' artifacts but no run: pass --resume to reuse them, or choose another --out"
            )
    run.root.mkdir(parents=True, exist_ok=True)
    started = utc_now()
    sittings: list[dict[str, Any]] = []
    if run.state.exists():
        state = json.loads(run.state.read_text())
        started = state.get("started", started)
        sittings = list(state.get("sittings", []))
        stale = protocols.stale(state.get("protocols"))
        if not cfg.policy.checkpoint:  # a π0 trained in the run: the given checkpoint's keys are not in its folder
            stale.pop("checkpoint", None)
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
    sittings.append({"started": utc_now(), "finished": None, "wall_seconds": None})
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
