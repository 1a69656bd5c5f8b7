"""Camera records and the per-pixel rays a camera-aware policy is given.

A :class:`CameraRecord` is what a frame needs to say which camera drew it: the pose in the world frame
(MuJoCo convention: the camera looks along its −z with +y up), the vertical field of view and the
image size. :func:`plucker_map` turns one into the 6-channel Plücker ray map of its pixels, the camera
input of "Do You Know Where Your Camera Is?" (arXiv 2510.02268): for each pixel the unit direction d
of its ray and the ray's moment o × d (o the camera centre), which together fix the ray in space
independently of where along it o sits (Plücker, 1865; see Sitzmann et al., NeurIPS 2021, for their
use as a camera embedding).

Image convention: row 0 is the top of the image (the upright frames :class:`vantage.sim.render.FastRenderer`
returns), column 0 its left; a pixel's ray goes through its centre.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from vantage.errors import VantageError
from vantage.viewpoints import CameraPose

#: the observation that tells a camera-aware policy where its camera is: :func:`pose_vector` of the pose
CAMERA_KEY = "camera_pose"


def pose_vector(pos: Sequence[float], quat_wxyz: Sequence[float]) -> np.ndarray:
    """A camera pose as the observation ``camera_pose`` holds it: (7,) float32, position then quaternion (w first)."""
    return np.asarray([*pos, *quat_wxyz], dtype=np.float32)


@dataclass(frozen=True)
class CameraRecord:
    """The camera that drew a frame: world pose, vertical field of view (degrees) and image size."""

    pose: CameraPose
    fovy_deg: float
    width: int
    height: int

    def __post_init__(self) -> None:
        numbers = [*self.pose.pos, *self.pose.quat_wxyz, self.fovy_deg]
        if len(self.pose.pos) != 3 or len(self.pose.quat_wxyz) != 4:
            raise VantageError("a camera pose needs 3 position numbers and 4 quaternion numbers (w, x, y, z)")
        if not all(math.isfinite(x) for x in numbers):
            raise VantageError("the camera record holds NaN or infinity: measure or render the camera again")
        if abs(math.sqrt(sum(q * q for q in self.pose.quat_wxyz)) - 1) > 1e-3:
            raise VantageError("the camera orientation is not a unit quaternion (w, x, y, z): normalize it")
        if not 0 < self.fovy_deg < 180:
            raise VantageError(f"fovy {self.fovy_deg}°: give a field of view between 0 and 180 degrees")
        if self.width < 1 or self.height < 1:
            raise VantageError(f"image size {self.width}x{self.height} is empty: give a positive size")

    def as_dict(self) -> dict[str, Any]:
        return {**self.pose.as_dict(), "fovy_deg": float(self.fovy_deg), "width": self.width, "height": self.height}

    @classmethod
    def from_dict(cls, record: dict[str, Any]) -> CameraRecord:
        """A record as :meth:`as_dict` writes it; a malformed one is one line naming what is missing."""
        try:
            pose = CameraPose(tuple(float(x) for x in record["pos"]), tuple(float(x) for x in record["quat_wxyz"]))
            if len(pose.pos) != 3 or len(pose.quat_wxyz) != 4:
                raise ValueError("pos needs 3 numbers and quat_wxyz 4")
            fovy, width, height = float(record["fovy_deg"]), int(record["width"]), int(record["height"])
        except (KeyError, TypeError, ValueError) as exc:
            needs = "pos, quat_wxyz, fovy_deg, width, height"
            raise VantageError(f"not a camera record ({exc}): it needs {needs}") from None
        return cls(pose, fovy, width, height)

    def rotation(self) -> np.ndarray:
        """The 3×3 rotation from camera axes (x right, y up, z backwards) to world axes."""
        w, x, y, z = self.pose.quat_wxyz
        return Rotation.from_quat([x, y, z, w]).as_matrix()


def pixel_directions(camera: CameraRecord) -> np.ndarray:
    """Unit world directions (H, W, 3) of the rays through each pixel's centre."""
    tan_half = np.tan(np.radians(camera.fovy_deg) / 2)
    cols = (2 * (np.arange(camera.width) + 0.5) / camera.width - 1) * tan_half * camera.width / camera.height
    rows = (1 - 2 * (np.arange(camera.height) + 0.5) / camera.height) * tan_half
    x, y = np.meshgrid(cols, rows)  # (H, W): x grows to the right, y upwards
    local = np.stack([x, y, -np.ones_like(x)], axis=-1)
    world = local @ camera.rotation().T
    return world / np.linalg.norm(world, axis=-1, keepdims=True)


def plucker_map(camera: CameraRecord) -> np.ndarray:
    """The Plücker ray map (6, H, W) float32: channels 0–2 the unit direction d of each pixel's ray,
    channels 3–5 its moment o × d about the world origin (o: the camera centre)."""
    d = pixel_directions(camera)
    o = np.asarray(camera.pose.pos, dtype=float)
    m = np.cross(np.broadcast_to(o, d.shape), d)
    return np.concatenate([d, m], axis=-1).transpose(2, 0, 1).astype(np.float32)


def project(camera: CameraRecord, point: np.ndarray) -> tuple[float, float] | None:
    """Where a world point appears: (row, column) in pixels (pixel centres at .5), or None behind the camera."""
    local = (np.asarray(point, dtype=float) - np.asarray(camera.pose.pos, dtype=float)) @ camera.rotation()
    if local[2] >= 0:
        return None
    tan_half = np.tan(np.radians(camera.fovy_deg) / 2)
    x = local[0] / -local[2] / (tan_half * camera.width / camera.height)
    y = local[1] / -local[2] / tan_half
    return (1 - y) * camera.height / 2, (x + 1) * camera.width / 2


def distance_to_ray(camera: CameraRecord, row: int, col: int, point: np.ndarray) -> float:
    """The distance from a world point to the ray of pixel (row, col): ‖(p − o) × d‖ for a unit d."""
    d = pixel_directions(camera)[row, col]
    offset = np.asarray(point, dtype=float) - np.asarray(camera.pose.pos, dtype=float)
    return float(np.linalg.norm(np.cross(offset, d)))
