"""Camera distributions for training data: which camera(s) draw each demonstration.

A run's Dθ draws every demonstration from one view; a :class:`CameraPlan` gives each demonstration
its own camera(s) instead, drawn with a seed:

* ``uniform``: each demonstration's ``views_per_demo`` views drawn uniformly over Θ, independently.
* ``stair``: the first demonstration draws its views uniformly over Θ; each next one keeps all but one
  of the previous demonstration's views and draws a new one in place of the oldest (the "stair" order
  of Gao et al., RSS 2024, and of arXiv 2510.02268: a rig with a few cameras, one moved between takes).
* ``peer``: arXiv 2510.02268's distribution, which leaves Θ's rotations about fixed pivots: the camera
  looks at a point jittered in a 0.3 m cube around the workspace centre (the rig's lower pivot) from
  an elevation of 30–60°, an azimuth within 90° of the default camera's either side, and a distance of
  0.7–1.2 m. Its poses carry no view of Θ.

A plan with ``views_per_demo`` m over N demonstrations is N × m rendered demonstrations (each view of a
demonstration a copy of its trajectory), the cost of N takes with m cameras rigged at once.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from vantage.errors import SettingError
from vantage.viewpoints import CameraPose, CameraRig, Viewpoint

CAMERA_PLANS = ("uniform", "stair", "peer")

#: arXiv 2510.02268's camera distribution (its appendix): look-at jitter, elevation, azimuth, distance
PEER_LOOK_AT_CUBE_M = 0.3
PEER_ELEVATION_DEG = (30.0, 60.0)
PEER_AZIMUTH_HALF_SPAN_DEG = 90.0
PEER_DISTANCE_M = (0.7, 1.2)


@dataclass(frozen=True)
class CameraPlan:
    """How the cameras of ``demos`` demonstrations are drawn: ``kind`` (uniform, stair or peer), the views
    each demonstration is rendered from, and the seed of the draw."""

    kind: str
    demos: int
    views_per_demo: int = 1
    seed: int = 0

    def __post_init__(self) -> None:
        if self.kind not in CAMERA_PLANS:
            raise SettingError("cameras", self.kind, f"use one of {', '.join(CAMERA_PLANS)}")
        if self.demos < 1:
            raise SettingError("demos", self.demos, "give at least 1")
        if self.views_per_demo < 1:
            raise SettingError("views_per_demo", self.views_per_demo, "give at least 1")

    @property
    def rendered(self) -> int:
        """Rendered demonstrations: each of the ``demos`` once per view."""
        return self.demos * self.views_per_demo

    def as_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "demos": self.demos, "views_per_demo": self.views_per_demo, "seed": self.seed}

    def label(self) -> str:
        per = f", {self.views_per_demo} views each" if self.views_per_demo > 1 else ""
        return f"{self.kind} cameras over {self.demos} demos{per} (seed {self.seed})"


@dataclass(frozen=True)
class Placement:
    """One camera of one demonstration: its pose, and its view of Θ when it is one."""

    pose: CameraPose
    view: Viewpoint | None


def draw_cameras(plan: CameraPlan, rig: CameraRig) -> list[list[Placement]]:
    """For each demonstration, its ``plan.views_per_demo`` cameras (the same plan and rig: the same poses)."""
    rng = np.random.default_rng(plan.seed)
    if plan.kind == "peer":
        return [[peer_placement(rig, rng) for _ in range(plan.views_per_demo)] for _ in range(plan.demos)]
    views = [_uniform_view(rng) for _ in range(plan.views_per_demo)]
    drawn = [list(views)]
    for i in range(1, plan.demos):
        if plan.kind == "stair":
            views[(i - 1) % plan.views_per_demo] = _uniform_view(rng)  # the oldest view moves
        else:
            views = [_uniform_view(rng) for _ in range(plan.views_per_demo)]
        drawn.append(list(views))
    return [[Placement(rig.pose_for(v), v) for v in demo] for demo in drawn]


def _uniform_view(rng: np.random.Generator) -> Viewpoint:
    return Viewpoint.from_unit(rng.random(2))


def peer_placement(rig: CameraRig, rng: np.random.Generator) -> Placement:
    """A camera from arXiv 2510.02268's distribution around the rig's workspace centre (its lower pivot)."""
    centre = np.asarray(rig.pivot_v, dtype=float)
    default_offset = np.asarray(rig.default.pos, dtype=float) - centre
    default_azimuth = np.arctan2(default_offset[1], default_offset[0])
    half = PEER_LOOK_AT_CUBE_M / 2
    target = centre + rng.uniform(-half, half, 3)
    elevation = np.radians(rng.uniform(*PEER_ELEVATION_DEG))
    azimuth = default_azimuth + np.radians(rng.uniform(-PEER_AZIMUTH_HALF_SPAN_DEG, PEER_AZIMUTH_HALF_SPAN_DEG))
    distance = rng.uniform(*PEER_DISTANCE_M)
    direction = np.array([np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth), np.sin(elevation)])
    return Placement(look_at(target + distance * direction, target), None)


def look_at(position: np.ndarray, target: np.ndarray) -> CameraPose:
    """The pose at ``position`` whose optical axis (MuJoCo: the camera's −z) points at ``target``, image
    rows level with the ground (camera +x horizontal)."""
    back = np.asarray(position, dtype=float) - np.asarray(target, dtype=float)
    back /= np.linalg.norm(back)
    right = np.cross([0.0, 0.0, 1.0], back)
    if np.linalg.norm(right) < 1e-9:  # looking straight down: any horizontal right will do
        right = np.array([0.0, 1.0, 0.0])
    right /= np.linalg.norm(right)
    up = np.cross(back, right)
    x, y, z, w = Rotation.from_matrix(np.column_stack([right, up, back])).as_quat()
    quat = (w, x, y, z) if w >= 0 else (-w, -x, -y, -z)
    return CameraPose(tuple(float(c) for c in position), tuple(float(c) for c in quat))
