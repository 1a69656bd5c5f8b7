"""Record a real success landscape: fine-tune π0 on every candidate view once and evaluate each.

Uses a run config with a finite candidate set (``study.optimizer.candidates``) and its run folder:
every candidate θ gets the run's own candidate job (render Dθ, fine-tune from π0 on D0 ∪ Dθ, success
over the objective's views), so what a run did already is reused by key and the rest is filled in;
a ``vantage run --resume`` started later in the same folder reuses the landscape's jobs the same way.
The result, view → (successes, trials), goes to
``benchmarks/landscapes/<name>.json`` for ``benchmarks/landscape_replay.py`` and, since format version 2
(each record also holds its counts per objective view), for ``benchmarks/composite_replay.py``.

A whole landscape takes many CPU hours, more than one sitting, and a run folder may not outlive its
machine. So each view's record goes, as soon as it is measured, to ``<name>.partial.json`` beside the
result (commit it between sittings): a later sitting measures only the views it lacks, provided the
settings the counts depend on (the fingerprint below) are the same; the partial file is removed when
the landscape is whole.

    .venv/bin/python benchmarks/lift_landscape.py [--config configs/lift_cpu_table1.yaml] [--out runs/lift_cpu_table1]
        [--name lift_bc_cpu] [--workers N]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from _report import ROOT, machine, reproduce_command, update_section
from vantage.execution import make_executor
from vantage.fileio import write_json
from vantage.pipeline.artifacts import RunDir, view_name
from vantage.pipeline.config import RunConfig, load_config
from vantage.pipeline.jobs import BaseJob, CandidateJob, DemosJob, execute
from vantage.pipeline.recorded import landscape_fingerprint
from vantage.pipeline.run import run_single
from vantage.viewpoints import DEFAULT_VIEW, Viewpoint

LANDSCAPES = ROOT / "benchmarks" / "landscapes"


def recorded_so_far(path: Path, fingerprint: str) -> dict:
    """The partial landscape of earlier sittings (``views`` and ``work``), empty when there is none."""
    if not path.exists():
        return {"fingerprint": fingerprint, "views": [], "work": []}
    partial = json.loads(path.read_text())
    if partial.get("fingerprint") != fingerprint:
        raise SystemExit(
            f"{path.name} was recorded under other settings (config, π0 or protocol): "
            "delete it to record the landscape again from the start"
        )
    return partial


def merged_work(earlier: list[dict], run: RunDir) -> list[dict]:
    """The candidates' logged work of earlier sittings and of this run folder, each piece once."""
    seen = {(w["kind"], w["key"]) for w in earlier}
    return earlier + [w for w in run.work() if (w["kind"], w["key"]) not in seen]


def work_minutes_per_candidate(work: list[dict], n_views: int) -> dict[str, float]:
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


def view_record(view: Viewpoint, observation: dict) -> dict:
    """A mount's record from its candidate job's observation: the sums and the counts per objective view."""
    per_view = [{key: r[key] for key in ("view", "successes", "trials")} for r in observation["per_view"]]
    return {"view": view.as_list(), "successes": observation["successes"], "trials": observation["trials"],
            "per_view": per_view}  # fmt: skip


def with_workers(cfg: RunConfig, workers: int | None) -> RunConfig:
    """``cfg`` measuring ``workers`` candidates at once: how work is spread, so no count and not the
    landscape's fingerprint changes (a core can be left to other work)."""
    if workers is None:
        return cfg
    if workers < 1:
        raise SystemExit(f"error: --workers {workers}: give 1 or more")
    return cfg.model_copy(update={"execution": cfg.execution.model_copy(update={"workers": workers})})


def pi0_origin(cfg: RunConfig) -> str:
    """Where the landscape's π0 came from: the config's checkpoint, or trained by the run on D0."""
    if cfg.policy.checkpoint:
        return f"`{cfg.policy.checkpoint}`"
    return f"`{cfg.policy.family}` `{cfg.policy.preset}` trained on D0, {cfg.demos.episodes} demos"


def landscape_table(records: list[dict]) -> str:
    """The landscape as a markdown grid: rows v, columns h, cells successes/trials."""
    hs = sorted({r["view"][0] for r in records})
    vs = sorted({r["view"][1] for r in records})
    cell = {tuple(r["view"]): f"{r['successes']}/{r['trials']}" for r in records}
    lines = ["| v \\ h | " + " | ".join(f"{h:g}" for h in hs) + " |", "|---|" + "---:|" * len(hs)]
    lines += [f"| {v:g} | " + " | ".join(cell.get((h, v), "") for h in hs) + " |" for v in vs]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="configs/lift_cpu_table1.yaml")
    parser.add_argument("--out", default="runs/lift_cpu_table1", help="the run folder of `vantage run`")
    parser.add_argument("--name", default="lift_bc_cpu")
    parser.add_argument(
        "--workers", type=int, help="candidates measured at once (default: the config's execution.workers)"
    )
    args = parser.parse_args()
    cfg = with_workers(load_config(ROOT / args.config), args.workers)
    candidates = cfg.study.optimizer.get("candidates")
    if not candidates:
        raise SystemExit(f"{args.config}: study.optimizer.candidates is empty: the landscape needs a finite view set")
    run_dir = str((ROOT / args.out).resolve())
    partial_path = LANDSCAPES / f"{args.name}.partial.json"
    partial = recorded_so_far(partial_path, landscape_fingerprint(cfg))
    views = [Viewpoint(h, v) for h, v in candidates]
    done = {tuple(r["view"]): r for r in partial["views"]}
    todo = [view for view in views if tuple(view.as_list()) not in done]
    print(f"{len(done)} of {len(views)} views recorded in earlier sittings, {len(todo)} to measure")
    started = time.perf_counter()
    if todo:
        with make_executor(cfg.execution) as executor:
            d0 = run_single(executor, DemosJob(cfg, run_dir, cfg.execution.workers), "demonstrations + D0")
            base = run_single(executor, BaseJob(cfg, run_dir, d0), "π0")
            jobs = [CandidateJob(cfg, run_dir, base, d0, (view,)) for view in todo]
            for outcome in tqdm(executor.run(execute, jobs), total=len(jobs), desc="landscape", unit="view"):
                if not outcome.ok:
                    raise SystemExit(f"view {todo[outcome.index]}: {outcome.error}")
                record = view_record(todo[outcome.index], outcome.value)
                done[tuple(record["view"])] = record
                work = merged_work(partial["work"], RunDir(run_dir))
                partial = {**partial, "views": list(done.values()), "work": work}
                write_json(partial_path, partial)  # atomic: a kill loses at most the views in flight
    records = [done[tuple(view.as_list())] for view in views]
    ev = cfg.evaluation
    per = work_minutes_per_candidate(partial["work"], len(ev.objective_views()))
    landscape = {
        "format": "vantage-landscape",
        "version": 2,  # 2: each view's record also holds its per-view counts (1: the sums only)
        "fingerprint": partial["fingerprint"],  # what `study.recorded` checks before it takes these counts
        "name": args.name,
        "task": cfg.task,
        "policy": {"family": cfg.policy.family, "preset": cfg.policy.preset, "demos": cfg.demos.episodes},
        "finetune": cfg.finetune_settings().model_dump(mode="json"),
        "objective": {"views": [v.as_list() for v in ev.objective_views()], "rollouts": ev.rollouts, "seed": ev.seed},
        "config": args.config,
        "command": reproduce_command("lift_landscape.py", parser, args),
        "last_sitting_wall_s": round(time.perf_counter() - started, 1),
        "median_work_min_per_candidate": per,
        "machine": machine(),
        "views": records,
    }
    path = write_json(LANDSCAPES / f"{args.name}.json", landscape)
    partial_path.unlink(missing_ok=True)
    cost = ", ".join(f"{k} {v:g} min" for k, v in per.items())
    update_section(
        f"landscape_{args.name}",
        f"""## A recorded {cfg.task} landscape (`benchmarks/landscapes/{args.name}.json`)

`{landscape["command"]}`: π0 of the {cfg.task} table run ({pi0_origin(cfg)}), fine-tuned on D0 ∪ Dθ
({cfg.finetune_settings().describe()}) at each of the config's {len(records)} candidate mounts and evaluated over
the objective's {len(ev.objective_views())} views × {ev.rollouts} rollouts (successes / trials below). Each
candidate is the run's own job, so the fine-tunes the run folder already held were reused by key and the rest filled in.
Median work per candidate on one core: {cost}, so about {sum(per.values()) * len(records):.0f} CPU-minutes
for the whole landscape (two candidates at a time on this 2-core machine); this last sitting took
{landscape["last_sitting_wall_s"] / 60:.1f} min wall.

{landscape_table(records)}
""",
    )
    best = max(records, key=lambda r: r["successes"] / r["trials"])
    top = f"{best['view']} {best['successes']}/{best['trials']}"
    print(f"wrote {path.relative_to(ROOT)}: {len(records)} views, best {top}")


if __name__ == "__main__":
    main()
