"""``vantage camera board|calibrate``: a real camera's pose from an image of a ChArUco board."""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def _floats(text: str, count: int, what: str) -> tuple[float, ...]:
    from vantage.errors import VantageError

    try:
        values = tuple(float(x) for x in text.split(","))
    except ValueError:
        values = ()
    if len(values) != count:
        raise VantageError(f"{what} {text!r}: give {count} comma-separated numbers")
    return values


def _board_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--squares", default="5x7", help="squares across x down (default 5x7)")
    parser.add_argument("--square-m", type=float, default=0.04, help="side of a printed square in metres")
    parser.add_argument("--marker-m", type=float, default=0.03, help="side of a printed marker in metres")
    parser.add_argument("--dictionary", default="DICT_5X5_100", help="the ArUco dictionary (OpenCV's name)")


def _board(args: argparse.Namespace):
    from vantage.calibration import BoardSpec
    from vantage.errors import VantageError

    across, _, down = args.squares.partition("x")
    if not (across.isdigit() and down.isdigit()):
        raise VantageError(f"--squares {args.squares!r}: give across x down, e.g. 5x7")
    return BoardSpec(int(across), int(down), args.square_m, args.marker_m, args.dictionary)


def register(subparsers: argparse._SubParsersAction) -> None:
    camera = subparsers.add_parser("camera", help="a real camera's pose from an image of a ChArUco board")
    commands = camera.add_subparsers(dest="camera_command", metavar="ACTION", parser_class=type(camera))
    commands.required = True
    board = commands.add_parser("board", help="write the ChArUco board to print (PNG)")
    _board_options(board)
    board.add_argument("--pixels-per-square", type=int, default=200, help="resolution of the PNG")
    board.add_argument("--out", required=True, help="PNG file to write")
    board.set_defaults(func=run_board)
    calibrate = commands.add_parser("calibrate", help="estimate the camera's world pose; write its camera record")
    calibrate.add_argument("image", help="an image (PNG, JPEG) the camera took of the board")
    _board_options(calibrate)
    calibrate.add_argument("--fovy", type=float, required=True, help="the camera's vertical field of view (degrees)")
    calibrate.add_argument(
        "--board-pose",
        required=True,
        help="x,y,z,qw,qx,qy,qz: the board frame in the world (origin at its printed top-left corner, "
        "x along the top edge, y down the print, z into the board)",
    )
    calibrate.add_argument("--out", required=True, help="camera record (JSON) to write")
    calibrate.set_defaults(func=run_calibrate)


def run_board(args: argparse.Namespace) -> int:
    import cv2

    from vantage.errors import VantageError
    from vantage.fileio import atomic_path

    spec = _board(args)
    out = Path(args.out)
    with atomic_path(out, suffix=".png") as tmp:
        if not cv2.imwrite(str(tmp), spec.image(args.pixels_per_square)):
            raise VantageError(f"{out}: could not write a PNG there")
    width, height = spec.size_m
    print(f"wrote {out}: print it at {width * 100:g} x {height * 100:g} cm ({args.square_m * 100:g} cm squares)")
    return 0


def run_calibrate(args: argparse.Namespace) -> int:
    import cv2

    from vantage.calibration import calibrate_camera
    from vantage.errors import VantageError
    from vantage.fileio import write_json
    from vantage.viewpoints import CameraPose

    values = _floats(args.board_pose, 7, "--board-pose")
    image = cv2.imread(args.image, cv2.IMREAD_COLOR)
    if image is None:
        raise VantageError(f"{args.image}: not an image OpenCV reads (PNG or JPEG)")
    board_pose = CameraPose(values[:3], values[3:])
    record = calibrate_camera(cv2.cvtColor(image, cv2.COLOR_BGR2RGB), _board(args), board_pose, args.fovy)
    write_json(Path(args.out), record.as_dict())
    pos = ", ".join(f"{x:.4f}" for x in record.pose.pos)
    print(f"wrote {args.out}: camera at ({pos}) m, {record.width}x{record.height}, fovy {record.fovy_deg:g}°")
    print(json.dumps(record.as_dict()))
    return 0
