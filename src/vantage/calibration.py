"""Where a real camera stands: its pose from one image of a ChArUco board at a known place (OpenCV).

A ChArUco board is a chessboard whose white squares hold ArUco markers, so each inner corner is found
and named even when part of the board is hidden (Garrido-Jurado et al., Pattern Recognition 2014). With
the camera's intrinsics (here from its vertical field of view, square pixels and a centred principal
point: the pinhole MuJoCo draws) and the corners' board coordinates, ``cv2.solvePnP`` gives the board's
pose in the camera; the board's known pose in the world turns that into the camera's world pose, as a
:class:`~vantage.cameras.CameraRecord` that ``vantage dataset import --camera-record`` attaches to a
recording.

Board frame (OpenCV's): origin at the board's top-left corner as printed, x along its top edge to the
right, y down the printed image, z into the board. ``board_pose`` is that frame's pose in the world.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from vantage.cameras import CameraRecord
from vantage.errors import VantageError
from vantage.viewpoints import CameraPose

#: OpenCV's camera axes (x right, y down, z forward) in MuJoCo's (x right, y up, z backward)
_CV_TO_MUJOCO = np.diag([1.0, -1.0, -1.0])
#: fewer corners than this leave the pose poorly fixed
MIN_CORNERS = 6


@dataclass(frozen=True)
class BoardSpec:
    """A ChArUco board: squares across and down, the square and marker sides in metres, the ArUco dictionary."""

    squares_x: int = 5
    squares_y: int = 7
    square_m: float = 0.04
    marker_m: float = 0.03
    dictionary: str = "DICT_5X5_100"

    def __post_init__(self) -> None:
        if self.squares_x < 2 or self.squares_y < 2:
            raise VantageError(f"a {self.squares_x}x{self.squares_y} board has no inner corner: give at least 2x2")
        if not 0 < self.marker_m < self.square_m:
            raise VantageError(f"marker {self.marker_m} m, square {self.square_m} m: a marker must fit in its square")

    def board(self):
        """The OpenCV ``CharucoBoard``."""
        import cv2

        if not hasattr(cv2.aruco, self.dictionary):
            raise VantageError(f"unknown ArUco dictionary {self.dictionary!r}: use one of OpenCV's, e.g. DICT_5X5_100")
        dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))
        return cv2.aruco.CharucoBoard((self.squares_x, self.squares_y), self.square_m, self.marker_m, dictionary)

    def image(self, pixels_per_square: int = 200) -> np.ndarray:
        """The board to print, (H, W) uint8, edge to edge (no margin: print it at ``square_m`` a square)."""
        size = (self.squares_x * pixels_per_square, self.squares_y * pixels_per_square)
        return self.board().generateImage(size, marginSize=0)

    @property
    def size_m(self) -> tuple[float, float]:
        """Width and height of the board in metres."""
        return self.squares_x * self.square_m, self.squares_y * self.square_m


def intrinsics(fovy_deg: float, width: int, height: int) -> np.ndarray:
    """The 3×3 pinhole matrix of a camera of vertical field of view ``fovy_deg``, square pixels, centred
    principal point (OpenCV's pixel centres: the image centre is at ((W − 1)/2, (H − 1)/2))."""
    if not 0 < fovy_deg < 180:
        raise VantageError(f"fovy {fovy_deg}°: give a field of view between 0 and 180 degrees")
    f = (height / 2) / math.tan(math.radians(fovy_deg) / 2)
    return np.array([[f, 0.0, (width - 1) / 2], [0.0, f, (height - 1) / 2], [0.0, 0.0, 1.0]])


def calibrate_camera(image: np.ndarray, board: BoardSpec, board_pose: CameraPose, fovy_deg: float) -> CameraRecord:
    """The world pose of the camera that took ``image`` (H, W, 3 RGB or H, W grey, uint8) of ``board``
    lying at ``board_pose``; a board not found, or found at too few corners, is one line."""
    import cv2

    gray = image if image.ndim == 2 else cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_RGB2GRAY)
    height, width = gray.shape
    charuco = board.board()
    corners, ids, _, _ = cv2.aruco.CharucoDetector(charuco).detectBoard(gray)
    found = 0 if ids is None else len(ids)
    if found < MIN_CORNERS:
        raise VantageError(
            f"the ChArUco board shows {found} corners in this image (at least {MIN_CORNERS} needed): "
            "check the board settings (--squares, --dictionary) and that the whole board is in view"
        )
    object_points, image_points = charuco.matchImagePoints(corners, ids)
    ok, rvec, tvec = cv2.solvePnP(object_points, image_points, intrinsics(fovy_deg, width, height), None)
    if not ok:
        raise VantageError("solvePnP found no camera pose for the board's corners: take another image")
    board_in_camera = cv2.Rodrigues(rvec)[0]
    centre_in_board = -board_in_camera.T @ tvec.ravel()
    w, x, y, z = board_pose.quat_wxyz
    board_to_world = Rotation.from_quat([x, y, z, w]).as_matrix()
    position = board_to_world @ centre_in_board + np.asarray(board_pose.pos, dtype=float)
    axes = board_to_world @ board_in_camera.T @ _CV_TO_MUJOCO
    qx, qy, qz, qw = Rotation.from_matrix(axes).as_quat()
    quat = (qw, qx, qy, qz) if qw >= 0 else (-qw, -qx, -qy, -qz)
    pose = CameraPose(tuple(float(c) for c in position), tuple(float(q) for q in quat))
    return CameraRecord(pose, fovy_deg, width, height)


def rotation_error_deg(a: CameraPose, b: CameraPose) -> float:
    """The angle of the rotation between two poses' orientations, in degrees."""
    qa = Rotation.from_quat([*a.quat_wxyz[1:], a.quat_wxyz[0]])
    qb = Rotation.from_quat([*b.quat_wxyz[1:], b.quat_wxyz[0]])
    return float(np.degrees((qa.inv() * qb).magnitude()))
