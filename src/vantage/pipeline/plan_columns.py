"""Camera-plan columns of ``vantage run``: a camera per demonstration instead of a searched view.

A ``camera_plans`` entry (uniform over Θ, stair order, the peer's distribution; :mod:`vantage.data.camera_plans`)
re-renders the first ``demos`` of the run's recordings, each from its own camera(s), and fine-tunes π0 once
on D0 ∪ that rendering, with the run's fine-tune settings and the entry's seed. It has nothing to search:
its one fine-tune goes to the final evaluation beside the strategies' choices, on the same cameras,
rollouts and held-out scenes (so it is paired with π0 and with every other column). Keys follow the
rest of the run's: a rerun or a resume finds the rendering and the fine-tune it made.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from vantage.data.camera_plans import CameraPlan
from vantage.errors import VantageError
from vantage.execution import Executor
from vantage.pipeline.artifacts import RunDir, content_key, timed_work
from vantage.pipeline.config import RunConfig
from vantage.pipeline.jobs import base_key, demos_key, execute
from vantage.pipeline.run_results import FinalSummary, PlanResult
from vantage.policies.base import key_values
from vantage.sim.scenery import FIXED_SCENERY, Scenery


def plan_data(run: RunDir, cfg: RunConfig, plan: CameraPlan, scenery: Scenery = FIXED_SCENERY) -> Path:
    """Where the plan's rendering of the run's demonstrations (in ``scenery``'s looks) lives."""
    looks = [scenery.as_dict()] if scenery.randomized else []  # a fixed arena's file keeps its name
    name = content_key(plan.as_dict(), cfg.image_size, cfg.render_profile, *looks)
    return run.data(demos_key(cfg)) / f"cameras_{name}.hdf5"


def plan_finetune_key(cfg: RunConfig, plan: CameraPlan) -> str:
    """Key of π0 fine-tuned on D0 ∪ the plan's rendering: π0's key, the plan, the fine-tune settings, the seed."""
    return content_key(base_key(cfg), {"cameras": plan.as_dict()}, key_values(cfg.finetune_settings()), cfg.seed)


@dataclass(frozen=True)
class PlanJob:
    """Render a camera plan's demonstrations and fine-tune π0 on D0 ∪ them (each found by key when made);
    returns the fine-tune's folder."""

    cfg: RunConfig
    run_dir: str
    base: str
    d0: str
    plan: CameraPlan

    def run(self) -> str:
        from vantage.data.render import render_with_cameras
        from vantage.training import checkpoint_intact
        from vantage.training.finetune import finetune

        cfg, run = self.cfg, RunDir(self.run_dir)
        key = demos_key(cfg)
        data = plan_data(run, cfg, self.plan, cfg.training_scenery())
        started = time.perf_counter()
        rendered = render_with_cameras(run.demos(key), self.plan, data, size=cfg.image_size,
                                       profile=cfg.render_profile, progress=False,
                                       scenery=cfg.training_scenery())  # fmt: skip
        if not rendered.reused:
            run.log_work("render", f"{key}/{data.name}", time.perf_counter() - started)
        ft_key = plan_finetune_key(cfg, self.plan)
        out = run.policy("ft", ft_key)
        if not checkpoint_intact(out):
            with timed_work(run, "finetune", ft_key, cameras=self.plan.as_dict()):
                finetune(self.base, [self.d0, data], out, seed=cfg.seed, overrides=cfg.finetune.overrides(),
                         device=cfg.policy.device, progress=False)  # fmt: skip
        return str(out)


def plan_policies(
    executor: Executor, cfg: RunConfig, run: RunDir, base: str, d0: str, progress: bool
) -> dict[str, str]:
    """Every camera-plan column's fine-tune (made side by side where missing), by column name."""
    entries = cfg.plan_entries()
    if not entries:
        return {}
    jobs = [PlanJob(cfg.for_plan(e), str(run.root), base, d0, e.plan(cfg.seed)) for e in entries]
    out: dict[str, str] = {}
    bar = tqdm(total=len(jobs), desc="camera plans: render + fine-tune", unit="job", disable=not progress)
    for outcome in executor.run(execute, jobs):
        name = entries[outcome.index].name
        if not outcome.ok:
            raise VantageError(f"camera plan {name} failed: {outcome.error}")
        out[name] = outcome.value
        bar.update(1)
    bar.close()
    return out


def plan_results(cfg: RunConfig, run: RunDir, policies: dict[str, str], finals: dict[str, FinalSummary | None]
                 ) -> list[PlanResult]:  # fmt: skip
    """The camera-plan columns as the results hold them: the plan, its fine-tune, its final evaluation and
    the CPU minutes the work log holds for its rendering, fine-tune and evaluations."""
    work = run.work()
    out = []
    for entry in cfg.plan_entries():
        plan, policy = entry.plan(cfg.seed), policies.get(entry.name)
        folder = Path(policy).name if policy else None
        data = plan_data(run, cfg, plan, cfg.training_scenery()).name
        seconds = [line["seconds"] for line in work
                   if (line["kind"] == "finetune" and f"ft-{line['key']}" == folder)
                   or (line["kind"] == "evaluate" and line.get("policy") == folder)
                   or (line["kind"] == "render" and line["key"].endswith(f"/{data}"))]  # fmt: skip
        out.append(PlanResult(
            name=entry.name, cameras=plan.as_dict(), policy=run.relative(policy) if policy else None,
            final=finals.get(entry.name), demos=plan.rendered,
            cpu_minutes=round(sum(seconds) / 60, 1) if seconds else None, column=entry.column, seed=entry.seed,
        ))  # fmt: skip
    return out
