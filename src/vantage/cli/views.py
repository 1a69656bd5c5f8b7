"""``vantage pose``, ``vantage views`` and ``vantage snapshot``: look at the viewpoint space Θ."""

from __future__ import annotations

import argparse
import json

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

    snap = subparsers.add_parser("snapshot", help="render a labelled contact sheet of a seeded scene over views")
    snap.add_argument("--task", required=True, help=f"one of {', '.join(TASKS)}")
    snap.add_argument("--views", default="grid67", help=VIEW_SET_HELP)
    snap.add_argument("--out", required=True, help="PNG file to write")
    snap.add_argument("--seed", type=int, default=0, help="seed of the scene (and of random:N)")
    snap.add_argument("--size", type=int, default=84, help="tile size in pixels (square)")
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
    path = write_contact_sheet(task, views, args.out, seed=args.seed, size=args.size)
    print(f"wrote {path} ({len(views)} views of {task.name}, seed {args.seed})")
    return 0
