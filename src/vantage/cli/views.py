"""``vantage pose``, ``vantage views`` and ``vantage snapshot``: look at the viewpoint space Θ."""

from __future__ import annotations

import argparse
import json

from vantage.cli.scenery_options import add_scenery_options, scenery_from
from vantage.data.camera_plans import CAMERA_PLANS
from vantage.sim.tasks import TASKS, get_task
from vantage.viewpoints import VIEW_SET_HELP, Viewpoint, resolve_view_set


def register(subparsers: argparse._SubParsersAction) -> None:
    pose = subparsers.add_parser("pose", help="camera pose (world frame) of a viewpoint for a task")
    pose.add_argument("--task", required=True, help=f"one of {', '.join(TASKS)}")
    pose.add_argument("--view", required=True, help="h,v in degrees, e.g. 30,15 or -90,-45")
    pose.add_argument("--json", action="store_true", help="print JSON")
    pose.set_defaults(func=run_pose)

    views = subparsers.add_parser("views", help="list a named set of viewpoints")
    views.add_argument("--set", dest="view_set", default="grid67", help=VIEW_SET_HELP)
    views.add_argument("--seed", type=int, default=0, help="seed for random:N")
    views.add_argument("--json", action="store_true", help="print JSON")
    views.set_defaults(func=run_views)

    plan = subparsers.add_parser(
        "plan", help="a recording schedule: the camera pose(s) of each demonstration, drawn by a camera plan"
    )
    plan.add_argument("--task", help=f"one of {', '.join(TASKS)} (its camera rig)")
    plan.add_argument(
        "--cameras",
        choices=CAMERA_PLANS,
        default="uniform",
        help="uniform over Θ (default: the measured best, docs/studies.md), stair order, or the peer's",
    )
    plan.add_argument("--demos", type=int, help="demonstrations to record")
    plan.add_argument("--config", help="instead: a run config whose camera-plan column (--column) to record for")
    plan.add_argument("--column", help="with --config: the camera_plans column (with seeds: NAME-s<seed>)")
    plan.add_argument("--views-per-demo", type=int, default=1, help="cameras rigged at once for each demonstration")
    plan.add_argument("--seed", type=int, default=0, help="the seed of the draw (the same as `vantage render`'s)")
    plan.add_argument("--json", action="store_true", help="print JSON")
    plan.set_defaults(func=run_plan)

    snap = subparsers.add_parser("snapshot", help="render a labelled contact sheet of a seeded scene over views")
    snap.add_argument("--task", required=True, help=f"one of {', '.join(TASKS)}")
    snap.add_argument("--views", default="grid67", help=VIEW_SET_HELP)
    snap.add_argument("--out", required=True, help="PNG file to write")
    snap.add_argument("--seed", type=int, default=0, help="seed of the scene (and of random:N)")
    snap.add_argument("--size", type=int, default=84, help="tile size in pixels (square)")
    add_scenery_options(snap)
    snap.set_defaults(func=run_snapshot)


def run_pose(args: argparse.Namespace) -> int:
    task = get_task(args.task)
    view = Viewpoint.parse(args.view)
    pose = task.rig.pose_for(view)
    record = {"task": task.name, "view": view.as_list(), **pose.as_dict()}
    if args.json:
        print(json.dumps(record))
    else:
        pos = ", ".join(f"{x:.4f}" for x in pose.pos)
        quat = ", ".join(f"{x:.4f}" for x in pose.quat_wxyz)
        print(f"{task.name} view ({view}): pos = ({pos})  quat_wxyz = ({quat})")
    return 0


def _asked_plan(args: argparse.Namespace):
    """The task and camera plan the flags name: a run config's camera-plan column, or --task/--cameras/--demos."""
    from vantage.data.camera_plans import CameraPlan
    from vantage.errors import VantageError

    if args.config or args.column:
        from vantage.pipeline.config import load_config

        if not (args.config and args.column):
            raise VantageError("--config and --column go together: give the run config and its camera_plans column")
        cfg = load_config(args.config)
        columns = {e.name: e for e in cfg.plan_entries()}
        if args.column not in columns:
            names = ", ".join(columns) or "none"
            raise VantageError(f"--column {args.column}: not a camera_plans column of {args.config}: use {names}")
        return cfg.task, columns[args.column].plan(cfg.seed)
    missing = [flag for flag, value in (("--task", args.task), ("--demos", args.demos)) if value is None]
    if missing:
        raise VantageError(f"give {', '.join(missing)} (or --config RUN.yaml --column NAME)")
    return args.task, CameraPlan(args.cameras, demos=args.demos, views_per_demo=args.views_per_demo, seed=args.seed)


def run_plan(args: argparse.Namespace) -> int:
    from vantage.data.camera_plans import draw_cameras

    task, plan = _asked_plan(args)
    schedule = [
        {
            "demo": i,
            "cameras": [{"view": None if p.view is None else p.view.as_list(), **p.pose.as_dict()} for p in demo],
        }
        for i, demo in enumerate(draw_cameras(plan, get_task(task).rig))
    ]
    if args.json:
        print(json.dumps({"task": task, "plan": plan.as_dict(), "demos": schedule}))
        return 0
    print(f"{task}: {plan.label()}")
    for entry in schedule:
        cameras = "; ".join(
            f"({camera['view'][0]:g}, {camera['view'][1]:g})" if camera["view"] is not None
            else "pos (" + ", ".join(f"{x:.3f}" for x in camera["pos"]) + ")"
            for camera in entry["cameras"]
        )  # fmt: skip
        print(f"  demo {entry['demo']:>4}  {cameras}")
    return 0


def run_views(args: argparse.Namespace) -> int:
    views = resolve_view_set(args.view_set, seed=args.seed)
    if args.json:
        print(json.dumps([v.as_list() for v in views]))
    else:
        for view in views:
            print(view)
    return 0


def run_snapshot(args: argparse.Namespace) -> int:
    from vantage.sim.snapshot import write_contact_sheet

    task = get_task(args.task)
    views = resolve_view_set(args.views, seed=args.seed)
    path = write_contact_sheet(task, views, args.out, seed=args.seed, size=args.size, scenery=scenery_from(args))
    print(f"wrote {path} ({len(views)} views of {task.name}, seed {args.seed})")
    return 0
