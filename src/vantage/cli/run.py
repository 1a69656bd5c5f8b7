"""``vantage run`` (the end-to-end study from one YAML config) and ``vantage report``."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:
    run = subparsers.add_parser("run", help="the whole study from one YAML config: demos, π0, search, report")
    run.add_argument("config", help="YAML run config, e.g. configs/quickstart.yaml")
    run.add_argument("--out", help="run folder (default: runs/<config name>)")
    run.add_argument("--resume", action="store_true", help="continue the run in --out, reusing finished work")
    run.add_argument(
        "--recompute-stale",
        action="store_true",
        help="with --resume: recompute the artifacts an older protocol of the code made (instead of refusing)",
    )
    run.add_argument("--executor", choices=["local", "ray"], help="override execution.executor")
    run.add_argument("--workers", type=int, help="override execution.workers (jobs in parallel)")
    run.add_argument("--ray-address", help="join this Ray cluster (e.g. auto or ray://head:10001)")
    run.add_argument("--seeds", help="repeat every column with these training and strategy seeds, e.g. 0,1,2 "
                     "(overrides the config's seeds)")  # fmt: skip
    run.add_argument("--only", help="run only these columns (compare or camera_plans names, comma-separated): a "
                     "later run without it adds the rest, reusing their work")  # fmt: skip
    run.add_argument(
        "--check", action="store_true", help="validate the config and the files it names, print the plan and stop"
    )
    run.set_defaults(func=run_run)

    report = subparsers.add_parser("report", help="(re)write RUN_DIR/report/report.html from a run's results")
    report.add_argument("run_dir", help="a folder written by vantage run")
    report.set_defaults(func=run_report)


def _with_execution(cfg, args: argparse.Namespace):
    from vantage.errors import VantageError
    from vantage.execution import ExecutionConfig

    changes = {
        k: v
        for k, v in {"executor": args.executor, "workers": args.workers, "ray_address": args.ray_address}.items()
        if v is not None
    }
    if not changes:
        return cfg
    if args.workers is not None and args.workers < 1:
        raise VantageError(f"--workers {args.workers}: give at least 1")
    execution = ExecutionConfig.model_validate({**cfg.execution.model_dump(), **changes})
    return cfg.model_copy(update={"execution": execution})


def _with_seeds(cfg, seeds: str | None):
    """``cfg`` with ``--seeds 0,1,2`` as its ``seeds`` (validated as the config key is)."""
    from vantage.errors import VantageError
    from vantage.pipeline.config import config_from_dict

    if seeds is None:
        return cfg
    try:
        values = [int(s) for s in seeds.split(",") if s.strip()]
    except ValueError:
        raise VantageError(f"--seeds {seeds}: give comma-separated non-negative integers, e.g. 0,1,2") from None
    return config_from_dict({**cfg.model_dump(mode="json"), "seeds": values}, "--seeds")


def run_run(args: argparse.Namespace) -> int:
    from vantage.pipeline.config import load_config

    cfg = _with_seeds(_with_execution(load_config(args.config), args), args.seeds)
    if args.only is not None:
        cfg = cfg.only([name.strip() for name in args.only.split(",") if name.strip()])
    out = args.out or f"runs/{cfg.name}"
    entries = cfg.entries()
    plan = ", ".join(
        [
            *(f"{e.name} ({e.strategy}, {cfg.rounds_of(e)} round(s))" for e in entries),
            *(f"{e.name} ({e.cameras} cameras, {e.demos}x{e.views_per_demo})" for e in cfg.plan_entries()),
        ]
    )
    where = (("trained", cfg.render_scenery), ("evaluated", cfg.evaluation.scenery))
    looks = ", ".join(f"{what} in randomized scenery" for what, kind in where if kind != "fixed")
    family = f"{cfg.policy.family}/{cfg.policy.preset}" + (f" ({looks})" if looks else "")
    print(f"{cfg.name}: {cfg.task}, {family}, budget {cfg.study.budget}: {plan}")
    from vantage.pipeline.run import preflight, run_pipeline

    if args.check:
        preflight(cfg)  # the files the config names (demos.source, policy.checkpoint, study.recorded)
        return 0

    results = run_pipeline(cfg, out, resume=args.resume, recompute_stale=args.recompute_stale)
    if results.tables.table1 or results.tables.table2:
        from vantage.report import tables_markdown

        print(tables_markdown(results))
    print(f"wrote {out}/results.json and {out}/report/report.html in {results.wall_seconds / 60:.1f} min")
    return 0


def run_report(args: argparse.Namespace) -> int:
    from vantage.report import load_results, write_report

    results = load_results(args.run_dir)
    path = write_report(results, args.run_dir)
    print(f"wrote {path}")
    return 0
