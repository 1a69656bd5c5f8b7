"""Record a landscape: π0 fine-tuned on every candidate mount of a run config, each evaluated once.

Every candidate θ gets the run's own candidate job (render Dθ, fine-tune from π0 on D0 ∪ Dθ, success
over the objective's views), in the run folder given, so what a ``vantage run`` there did already is
reused by key and the rest is filled in; a run started later in the same folder reuses the
landscape's jobs the same way.

A whole landscape takes many CPU hours, more than one sitting, and a run folder may not outlive its
machine. So each mount's record goes, as soon as it is measured, to ``<file>.partial.json`` beside
the landscape (keep it between sittings): a later sitting measures only the mounts it lacks, provided
the settings the counts depend on (the fingerprint) are the same; the partial file is removed when the
landscape is whole.
"""

from __future__ import annotations

import json
import os
import platform
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from vantage.errors import SettingError, VantageError
from vantage.execution import make_executor
from vantage.fileio import write_json
from vantage.landscapes.recorded import FORMAT, VERSION, landscape_fingerprint, view_record
from vantage.pipeline.artifacts import RunDir, view_name
from vantage.pipeline.config import RunConfig
from vantage.pipeline.jobs import BaseJob, CandidateJob, DemosJob, execute
from vantage.pipeline.run import run_single
from vantage.viewpoints import DEFAULT_VIEW, Viewpoint


@dataclass(frozen=True)
class Partial:
    """The mounts recorded so far under one fingerprint, and the logged work that measured them."""

    path: Path
    fingerprint: str
    views: dict[tuple[float, float], dict[str, Any]]
    work: list[dict[str, Any]]

    @classmethod
    def open(cls, path: Path, fingerprint: str) -> Partial:
        """Earlier sittings' records at ``path`` (none when it does not exist); records made under
        other settings are refused, since their counts are not this config's."""
        if not path.exists():
            return cls(path, fingerprint, {}, [])
        data = json.loads(path.read_text())
        if data.get("fingerprint") != fingerprint:
            raise VantageError(
                f"{path} was recorded under other settings (config, π0 or protocol): "
                "delete it to record the landscape again from the start"
            )
        return cls(path, fingerprint, {tuple(r["view"]): r for r in data["views"]}, list(data["work"]))

    def add(self, record: dict[str, Any], run: RunDir) -> None:
        """Keep ``record`` and the run folder's new logged work, then write the file atomically (a kill
        loses at most the mounts in flight)."""
        self.views[tuple(record["view"])] = record
        seen = {(w["kind"], w["key"]) for w in self.work}
        self.work.extend(w for w in run.work() if (w["kind"], w["key"]) not in seen)
        write_json(self.path, {"fingerprint": self.fingerprint, "views": list(self.views.values()), "work": self.work})


def partial_path(path: Path) -> Path:
    """Where the mounts of an unfinished landscape at ``path`` are kept."""
    return path.with_name(path.name.removesuffix(".json") + ".partial.json")


def with_workers(cfg: RunConfig, workers: int | None) -> RunConfig:
    """``cfg`` measuring ``workers`` candidates at once: how work is spread, so no count and not the
    landscape's fingerprint changes (a core can be left to other work)."""
    if workers is None:
        return cfg
    if workers < 1:
        raise SettingError("workers", workers, "give 1 or more")
    return cfg.model_copy(update={"execution": cfg.execution.model_copy(update={"workers": workers})})


def work_minutes_per_candidate(work: list[dict[str, Any]], n_views: int) -> dict[str, float]:
    """Median minutes of one candidate's logged work: render Dθ, fine-tune, evaluate."""
    kinds: dict[str, list[float]] = {"render": [], "finetune": [], "evaluate": []}
    d0_file = f"{view_name(DEFAULT_VIEW)}.hdf5"  # D0's render is shared, not a candidate's
    for line in work:
        if line["kind"] == "render" and line["key"].rsplit("/", 1)[-1] != d0_file:
            kinds["render"].append(line["seconds"])
        elif line["kind"] == "finetune" and len(line.get("views", [])) == 1:
            kinds["finetune"].append(line["seconds"])
        elif line["kind"] == "evaluate" and line.get("cameras") == n_views:
            kinds["evaluate"].append(line["seconds"])
    return {k: round(float(np.median(v)) / 60, 1) for k, v in kinds.items() if v}


def candidate_mounts(cfg: RunConfig) -> list[Viewpoint]:
    """The config's finite candidate set, the mounts a landscape is recorded at."""
    candidates = cfg.study.optimizer.get("candidates")
    if not candidates:
        raise VantageError(
            "study.optimizer.candidates is empty: a landscape needs a finite set of mounts; list them in the config"
        )
    return [Viewpoint(h, v) for h, v in candidates]


def record_landscape(
    cfg: RunConfig, run_dir: str | Path, path: str | Path, name: str, source: dict[str, str] | None = None,
    progress: bool = True,
) -> dict[str, Any]:  # fmt: skip
    """Measure every candidate mount of ``cfg`` not yet recorded in ``path``'s partial file (in the run
    folder ``run_dir``), then write the whole landscape to ``path`` and return it. ``source`` (the
    config file and the command that recorded it) is kept in the file as it is given."""
    path, run_dir = Path(path), str(Path(run_dir).resolve())
    mounts = candidate_mounts(cfg)
    partial = Partial.open(partial_path(path), landscape_fingerprint(cfg))
    todo = [view for view in mounts if tuple(view.as_list()) not in partial.views]
    if progress:
        print(f"{len(mounts) - len(todo)} of {len(mounts)} mounts recorded in earlier sittings, {len(todo)} to measure")
    started = time.perf_counter()
    if todo:
        with make_executor(cfg.execution) as executor:
            d0 = run_single(executor, DemosJob(cfg, run_dir, cfg.execution.workers), "demonstrations + D0", progress)
            base = run_single(executor, BaseJob(cfg, run_dir, d0), "π0", progress)
            jobs = [CandidateJob(cfg, run_dir, base, d0, (view,)) for view in todo]
            outcomes = executor.run(execute, jobs)
            for outcome in tqdm(outcomes, total=len(jobs), desc="landscape", unit="mount", disable=not progress):
                if not outcome.ok:
                    raise VantageError(f"mount {todo[outcome.index]}: {outcome.error}")
                partial.add(view_record(todo[outcome.index], outcome.value), RunDir(run_dir))
    ev = cfg.evaluation
    landscape = {
        "format": FORMAT,
        "version": VERSION,
        "fingerprint": partial.fingerprint,  # what `study.recorded` checks before it takes these counts
        "name": name,
        "task": cfg.task,
        "policy": {"family": cfg.policy.family, "preset": cfg.policy.preset, "demos": cfg.demos.episodes},
        "finetune": cfg.finetune_settings().model_dump(mode="json"),
        "objective": {"views": [v.as_list() for v in ev.objective_views()], "rollouts": ev.rollouts, "seed": ev.seed},
        **(source or {}),
        "last_sitting_wall_s": round(time.perf_counter() - started, 1),
        "median_work_min_per_candidate": work_minutes_per_candidate(partial.work, len(ev.objective_views())),
        "machine": {
            "cpu_count": os.cpu_count(),
            "processor": platform.processor() or platform.machine(),
            "python": platform.python_version(),
        },
        "views": [partial.views[tuple(view.as_list())] for view in mounts],
    }
    write_json(path, landscape)
    partial.path.unlink(missing_ok=True)
    return landscape
