"""``vantage demos``, ``vantage render`` and ``vantage dataset info|merge|import``."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from vantage.cli.scenery_options import add_scenery_options, scenery_from
from vantage.data.camera_plans import CAMERA_PLANS
from vantage.sim.meshes import DEFAULT_RENDER_PROFILE
from vantage.sim.tasks import TASKS
from vantage.viewpoints import Viewpoint


def register(subparsers: argparse._SubParsersAction) -> None:
    demos = subparsers.add_parser("demos", help="record scripted demonstrations as a robomimic HDF5 file")
    demos.add_argument("--task", required=True, help=f"one of {', '.join(TASKS)}")
    demos.add_argument("--episodes", type=int, default=50, help="episodes to attempt (failures are dropped)")
    demos.add_argument("--seed", type=int, default=0, help="collection seed: episode i uses scene seed*100000+i")
    demos.add_argument("--out", required=True, help="HDF5 file to write")
    demos.add_argument("--workers", type=int, default=1, help="parallel processes")
    demos.add_argument(
        "--action-noise",
        type=float,
        default=0.0,
        metavar="SIGMA",
        help="DART noise: execute the expert's action plus N(0, σ²) on its translation, record its own (default 0)",
    )
    demos.set_defaults(func=run_demos)

    render = subparsers.add_parser("render", help="re-render a dataset's images from a viewpoint")
    render.add_argument("--dataset", required=True, help="robomimic HDF5 with states and model_file")
    where = render.add_mutually_exclusive_group(required=True)
    where.add_argument("--view", help="h,v in degrees, e.g. 30,15: every demo from this view of Θ")
    where.add_argument(
        "--cameras",
        choices=CAMERA_PLANS,
        help="a camera per demo instead: uniform over Θ, stair order, or the peer's (arXiv 2510.02268) distribution",
    )
    where.add_argument(
        "--path", help="a moving camera instead: dv,dh[@h,v] degrees per step from a start view (poses kept)"
    )
    render.add_argument("--out", required=True, help="HDF5 file to write")
    render.add_argument("--size", type=int, default=84, help="square image size in pixels")
    render.add_argument(
        "--profile",
        default=DEFAULT_RENDER_PROFILE,
        help=f"render profile (default {DEFAULT_RENDER_PROFILE}): faces50, faces25, faces10 or full (robosuite's)",
    )
    render.add_argument("--workers", type=int, default=1, help="parallel processes")
    render.add_argument("--demos", type=int, help="keep only the first N demos (a view's share of a demo budget)")
    render.add_argument("--views-per-demo", type=int, default=1, help="--cameras: views each demo is drawn from")
    render.add_argument("--seed", type=int, default=0, help="--cameras: the seed of the camera draw")
    add_scenery_options(render)
    render.set_defaults(func=run_render)

    dataset = subparsers.add_parser("dataset", help="inspect, merge or import datasets")
    commands = dataset.add_subparsers(dest="dataset_command", metavar="ACTION", parser_class=type(dataset))
    commands.required = True
    info = commands.add_parser("info", help="demos, steps, observation keys, views, task")
    info.add_argument("file")
    info.add_argument("--json", action="store_true", help="print JSON")
    info.set_defaults(func=run_info)
    merge = commands.add_parser("merge", help="D0 ∪ Dθ (∪ …) into one training file")
    merge.add_argument("files", nargs="+", help="two or more datasets of one task")
    merge.add_argument("--out", required=True, help="HDF5 file to write")
    merge.set_defaults(func=run_merge)
    imp = commands.add_parser(
        "import", help="bring a robomimic HDF5 (robosuite ≤1.4 or 1.5) or a LeRobot v3.0 folder into Vantage"
    )
    imp.add_argument("file", help="robomimic HDF5 file, or LeRobot dataset folder (with meta/info.json)")
    imp.add_argument("--out", required=True, help="HDF5 file to write")
    imp.add_argument("--camera", help="LeRobot: the camera to keep, e.g. front or observation.images.front")
    imp.add_argument("--size", type=int, help="LeRobot: crop frames to a centred square and resize to N×N")
    imp.add_argument(
        "--camera-record", help="a camera record (JSON, `vantage camera calibrate`) to give every imported demo"
    )
    imp.set_defaults(func=run_import)
    export = commands.add_parser("export", help="write a Vantage dataset in another format (LeRobot v3.0)")
    export.add_argument("file", help="Vantage / robomimic HDF5 file")
    export.add_argument("--format", choices=["lerobot"], default="lerobot", help="the format to write")
    export.add_argument("--out", required=True, help="folder to create (must not exist)")
    export.add_argument(
        "--images",
        choices=["video", "png"],
        default="video",
        help="frames as an H.264 MP4 per camera (LeRobot's usual, lossy) or PNG inside the parquet (lossless)",
    )
    export.add_argument("--crf", type=int, default=None, help="H.264 quality, 0 (best) … 51 (default 10)")
    export.set_defaults(func=run_export)


def run_demos(args: argparse.Namespace) -> int:
    from vantage.data.collect import collect_demos

    path, attempted, kept = collect_demos(
        args.task, args.episodes, args.seed, args.out, workers=args.workers, action_noise=args.action_noise
    )
    print(f"wrote {path}: {kept} of {attempted} episodes kept ({100 * kept / attempted:.0f}% success)")
    return 0


def run_render(args: argparse.Namespace) -> int:
    from vantage.data.render import render_dataset

    if args.cameras:
        return _render_with_cameras(args)
    if args.path:
        return _render_moving(args)
    view = Viewpoint.parse(args.view)
    result = render_dataset(
        args.dataset, view, args.out, size=args.size, profile=args.profile, workers=args.workers, demos=args.demos,
        scenery=scenery_from(args),
    )  # fmt: skip
    verb = "found existing" if result.reused else "wrote"
    print(f"{verb} {result.path}: {result.demos} demos, {result.frames} frames from view ({view})")
    return 0


def _render_moving(args: argparse.Namespace) -> int:
    from vantage.data.render_moving import render_moving
    from vantage.viewpoints import parse_path

    path = parse_path(args.path)
    result = render_moving(args.dataset, path, args.out, size=args.size, profile=args.profile, workers=args.workers,
                           demos=args.demos, scenery=scenery_from(args))  # fmt: skip
    verb = "found existing" if result.reused else "wrote"
    print(f"{verb} {result.path}: {result.demos} demos, {result.frames} frames from a camera moving {path.label()}")
    return 0


def _render_with_cameras(args: argparse.Namespace) -> int:
    from vantage.data.camera_plans import CameraPlan
    from vantage.data.hdf5 import demo_names, open_dataset
    from vantage.data.render import render_with_cameras

    if args.demos is None:
        with open_dataset(args.dataset) as f:
            args.demos = len(demo_names(f))
    plan = CameraPlan(args.cameras, demos=args.demos, views_per_demo=args.views_per_demo, seed=args.seed)
    result = render_with_cameras(
        args.dataset, plan, args.out, size=args.size, profile=args.profile, workers=args.workers,
        scenery=scenery_from(args),
    )  # fmt: skip
    verb = "found existing" if result.reused else "wrote"
    print(f"{verb} {result.path}: {result.demos} demos, {result.frames} frames, {plan.label()}")
    return 0


def run_info(args: argparse.Namespace) -> int:
    from vantage.data.camera_records import cameras_in, plan_in, poses_in
    from vantage.data.hdf5 import info_of, open_dataset

    with open_dataset(args.file) as f:  # once: a large file's metadata is read in one pass
        summary = info_of(f, args.file)
        cameras = [None if c is None else c.as_dict() for c in cameras_in(f, args.file).values()]
        plan = plan_in(f)
        moving = len(poses_in(f, args.file))
    if args.json:
        print(json.dumps({**summary.as_dict(), "cameras": cameras, "camera_plan": plan, "moving_cameras": moving}))
        return 0
    print(f"{summary.path}")
    print(f"  task      {summary.task} (robosuite {summary.robosuite_version or 'unknown'})")
    kept = f" (kept {summary.kept} of {summary.attempted} attempted)" if summary.attempted is not None else ""
    print(f"  demos     {summary.demos}{kept}")
    print(f"  steps     {summary.steps} ({summary.steps / summary.demos:.1f} per demo)")
    print(f"  masks     {', '.join(f'{k}: {v}' for k, v in summary.masks.items()) or 'none'}")
    views = "; ".join(f"{h:g},{v:g}" for h, v in summary.views[:8]) or "none rendered"
    more = f" and {len(summary.views) - 8} more" if len(summary.views) > 8 else ""
    print(f"  views     {views}{more}")
    print(f"  cameras   {_cameras_line(cameras, plan)}{f'; {moving} moving (a pose per step)' if moving else ''}")
    looks = "fixed" if summary.scenery is None else "{kind} (seed {seed})".format(**summary.scenery)
    print(f"  scenery   {looks}")
    for key, shape in summary.obs.items():
        print(f"  obs       {key} {tuple(shape)}")
    return 0


def _cameras_line(cameras: list[dict | None], plan: dict | None) -> str:
    """How many demos have a camera record, how many distinct cameras, and the plan that drew them."""
    known = [c for c in cameras if c is not None]
    if not known:
        return "none recorded"
    distinct = {json.dumps(c, sort_keys=True) for c in known}
    first = known[0]
    fov = f"fovy {first['fovy_deg']:g}°, {first['width']}x{first['height']}"
    drawn = f"; {plan['kind']} plan, seed {plan['seed']}" if plan else ""
    return f"{len(known)} of {len(cameras)} demos, {len(distinct)} distinct ({fov}){drawn}"


def run_merge(args: argparse.Namespace) -> int:
    from vantage.data.hdf5 import info
    from vantage.data.merge import merge_datasets

    path = merge_datasets(args.files, args.out)
    summary = info(path)
    print(f"wrote {path}: {summary.demos} demos from {len(args.files)} datasets, masks {summary.masks}")
    return 0


def run_import(args: argparse.Namespace) -> int:

    record = _camera_record(args.camera_record) if args.camera_record else None
    code = _import(args)
    if record is not None:
        from vantage.data.camera_records import attach_camera

        demos = attach_camera(args.out, record)
        print(f"gave {demos} demos the camera of {args.camera_record}")
    return code


def _camera_record(path: str):
    from vantage.cameras import CameraRecord
    from vantage.errors import VantageError

    try:
        fields = json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise VantageError(f"--camera-record {path}: not a readable JSON file ({type(exc).__name__})") from None
    try:
        return CameraRecord.from_dict(fields if isinstance(fields, dict) else {})
    except VantageError as exc:
        raise VantageError(f"--camera-record {path}: {exc}") from None


def _import(args: argparse.Namespace) -> int:
    from vantage.data.legacy import import_dataset
    from vantage.data.lerobot import import_lerobot, is_lerobot_folder
    from vantage.errors import VantageError

    if Path(args.file).is_dir() or is_lerobot_folder(args.file):  # a folder can only be LeRobot's
        if args.size is not None and args.size < 8:
            raise VantageError(f"--size {args.size}: give at least 8 pixels")
        got = import_lerobot(args.file, args.out, camera=args.camera, size=args.size)
        origin = "a Vantage export" if got.written_by_vantage else "LeRobot; no simulator states"
        print(f"wrote {got.path}: {got.episodes} episodes, {got.frames} frames at {got.fps} fps from {got.camera} "
              f"({origin})")  # fmt: skip
        return 0
    if args.camera or args.size:
        raise VantageError(f"{args.file}: --camera and --size are for LeRobot folders (meta/info.json not found)")
    path, converted = import_dataset(args.file, args.out)
    note = "robosuite ≤1.4 controller config converted to 1.5" if converted else "metadata already robosuite 1.5"
    print(f"wrote {path} ({note})")
    return 0


def run_export(args: argparse.Namespace) -> int:
    from vantage.data.lerobot import DEFAULT_CRF, export_lerobot
    from vantage.errors import VantageError

    crf = DEFAULT_CRF if args.crf is None else args.crf
    if not 0 <= crf <= 51:
        raise VantageError(f"--crf {crf}: H.264 quality runs from 0 (best) to 51")
    if args.crf is not None and args.images == "png":
        raise VantageError("--crf is for --images video: PNG frames are lossless")
    path = export_lerobot(args.file, args.out, images=args.images, crf=crf)
    print(f"wrote {path}: LeRobot v3.0, frames as {'H.264 MP4' if args.images == 'video' else 'PNG'}")
    return 0
