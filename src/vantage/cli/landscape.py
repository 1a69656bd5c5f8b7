"""``vantage landscape record | show | replay | allocate``: a task's success at every candidate mount, measured
once and replayed offline (strategies, and final-evaluation rollout allocations, compared without a fine-tune)."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:
    landscape = subparsers.add_parser("landscape", help="record a success landscape over a config's mounts; replay it")
    commands = landscape.add_subparsers(dest="landscape_command", metavar="COMMAND", required=True)

    record = commands.add_parser("record", help="fine-tune π0 at every candidate mount of a run config, evaluate each")
    record.add_argument(
        "config", help="a run config with study.optimizer.candidates, e.g. configs/lift_cpu_table1.yaml"
    )
    record.add_argument("--to", required=True, help="the landscape file to write, e.g. landscapes/lift_bc_cpu.json")
    record.add_argument("--out", help="the run folder whose jobs it reuses and fills (default: runs/<config name>)")
    record.add_argument("--name", help="the landscape's name (default: the file's stem)")
    record.add_argument("--workers", type=int, help="mounts measured at once (default: the config's execution.workers)")
    record.set_defaults(func=run_record)

    show = commands.add_parser("show", help="a landscape's counts as a grid (rows v, columns h) and its best mount")
    show.add_argument("landscape", help="a landscape file")
    show.set_defaults(func=run_show)

    replay = commands.add_parser("replay", help="replay strategies on a recorded landscape over seeds, offline")
    replay.add_argument("landscape", help="a landscape file")
    replay.add_argument("--arms", default="vantage,random,grid", help="strategies to compare (default: %(default)s)")
    replay.add_argument("--seeds", type=int, default=20, help="replays per strategy (default: %(default)s)")
    replay.add_argument("--budget", type=int, default=16, help="fine-tunes per replay (default: %(default)s)")
    replay.add_argument("--q", type=int, default=4, help="views per batch (default: %(default)s)")
    replay.add_argument("--json", help="write the curves here (JSON)")
    replay.add_argument("--png", help="draw the curves here (PNG)")
    replay.set_defaults(func=run_replay)

    allocate = commands.add_parser(
        "allocate", help="final-evaluation rollouts: successive halving against today's fixed design, replayed"
    )
    allocate.add_argument("landscapes", nargs="+", help="version-2 landscape files (counts per objective view)")
    allocate.add_argument("--arms", default="fixed-half,halving,halving-2x,halving-2x-keep0.45,race",
                          help="allocations besides fixed (default: %(default)s)")  # fmt: skip
    allocate.add_argument("--replays", type=int, default=400, help="replays per landscape (default: %(default)s)")
    allocate.add_argument("--seed", type=int, default=0, help="seed of the replays' draws (default: %(default)s)")
    allocate.add_argument("--columns", help="columns per replay, comma-separated, each drawn at random from the "
                          "mounts (default: all of them)")  # fmt: skip
    allocate.add_argument("--json", help="write the results here (JSON)")
    allocate.set_defaults(func=run_allocate)


def run_record(args: argparse.Namespace) -> int:
    from vantage.landscapes.record import record_landscape, with_workers
    from vantage.pipeline.config import load_config

    cfg = with_workers(load_config(args.config), args.workers)
    path = Path(args.to)
    command = " ".join(["vantage landscape record", args.config, "--to", args.to]
                       + [f"--{k} {v}" for k, v in (("out", args.out), ("name", args.name)) if v])  # fmt: skip
    source = {"config": args.config, "command": command}
    landscape = record_landscape(cfg, args.out or f"runs/{cfg.name}", path, args.name or path.stem, source)
    best = max(landscape["views"], key=lambda r: r["successes"] / r["trials"])
    print(f"wrote {path}: {len(landscape['views'])} mounts, best {best['view']} {best['successes']}/{best['trials']}")
    return 0


def run_show(args: argparse.Namespace) -> int:
    from vantage.landscapes.recorded import landscape_table, read_landscape

    data = read_landscape(args.landscape)
    records = data["views"]
    best = max(records, key=lambda r: r["successes"] / r["trials"])
    policy = data.get("policy", {})
    name, model = data.get("name", Path(args.landscape).stem), f"{policy.get('family')}/{policy.get('preset')}"
    counts = f"{best['successes']}/{best['trials']}"
    print(f"{name}: {data.get('task')}, {model}, {len(records)} mounts, best {best['view']} {counts}")
    print(landscape_table(records))
    return 0


def _checked(name: str, value: int) -> int:
    from vantage.errors import SettingError

    if value < 1:
        raise SettingError(name, value, "give 1 or more")
    return value


def run_replay(args: argparse.Namespace) -> int:
    import torch

    from vantage.fileio import write_json
    from vantage.landscapes.recorded import RecordedLandscape
    from vantage.landscapes.replay import replay_arms, replay_table

    seeds, budget, q = _checked("seeds", args.seeds), _checked("budget", args.budget), _checked("q", args.q)
    torch.set_num_threads(1)  # a replay's GP fits are small: one thread is fastest and keeps seeds comparable
    land = RecordedLandscape.load(args.landscape)
    arms = [a for a in args.arms.split(",") if a]
    runs = []
    for mounts in (None, land.views):
        results = replay_arms(land, land.optimum, land.trials, arms, seeds, budget, q, mounts=mounts)
        results.update(seeds=seeds, budget=budget, q=q, landscape=args.landscape)
        runs.append(results)
    checkpoints = sorted({k for k in (q, 2 * q, 3 * q, budget) if k <= budget})
    print(replay_table(runs, checkpoints))
    if args.json:
        write_json(args.json, {"runs": runs})
    if args.png:
        from vantage.report.figures.replay import replay_curves

        replay_curves(runs, args.png, f"replay on {Path(args.landscape).name}, median of {seeds} seeds")
    return 0


def run_allocate(args: argparse.Namespace) -> int:
    from vantage.fileio import write_json
    from vantage.landscapes.allocation import allocation_table, per_view_rates, replay_allocations

    arms = [a for a in args.arms.split(",") if a]
    results = {}
    for path in args.landscapes:
        rates, rollouts = per_view_rates(path)
        for columns in _columns(args.columns, rates.shape[0]):
            result = replay_allocations(rates, rollouts, arms, args.replays, args.seed, columns)
            results[f"{Path(path).stem} ({columns} columns)"] = result
    print(allocation_table(results))
    if args.json:
        write_json(args.json, {"command": _allocate_command(args), "landscapes": results})
    return 0


def _columns(text: str | None, mounts: int) -> list[int]:
    from vantage.errors import SettingError

    if text is None:
        return [mounts]
    try:
        return [int(c) for c in text.split(",") if c.strip()]
    except ValueError:
        raise SettingError("columns", text, "give comma-separated integers, e.g. 5,21") from None


def _allocate_command(args: argparse.Namespace) -> str:
    columns = ["--columns", args.columns] if args.columns else []
    return " ".join(["vantage landscape allocate", *args.landscapes, "--arms", args.arms, *columns,
                     "--replays", str(args.replays), "--seed", str(args.seed)])  # fmt: skip
