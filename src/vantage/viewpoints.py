"""The viewpoint space Θ: viewpoints, named view sets, camera poses and moving-camera paths.

A viewpoint θ = (h, v) in degrees, h ∈ [-90, 90], v ∈ [-45, 45]. θ = (0, 0) is a task's
default camera; every other θ is a *rigid rotation of that default pose* in the world frame:
first about the world +y axis through the pivot ``pivot_v`` by v, then about the world +z
axis through ``pivot_h`` by h (the Vantage reference convention; with the reference pivots
v = -45 looks straight down and v = +45 looks horizontally from just above the table).

The optimizer works on ν ∈ [0, 1]²: h = (ν_h − 0.5)·180, v = (ν_v − 0.5)·90.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from vantage.errors import VantageError

H_RANGE = (-90.0, 90.0)
V_RANGE = (-45.0, 45.0)
_TOL = 1e-9


@dataclass(frozen=True, order=True)
class Viewpoint:
    """A camera placement θ = (h, v) in degrees (horizontal, vertical rotation)."""

    h: float
    v: float

    def __post_init__(self) -> None:
        h, v = float(self.h), float(self.v)
        if not (math.isfinite(h) and math.isfinite(v)):
            raise VantageError(f"view ({self.h}, {self.v}) is not finite: give h and v as numbers in degrees")
        if not H_RANGE[0] - _TOL <= h <= H_RANGE[1] + _TOL:
            raise VantageError(f"view h={h:g} is outside Θ: h must lie in [{H_RANGE[0]:g}, {H_RANGE[1]:g}] degrees")
        if not V_RANGE[0] - _TOL <= v <= V_RANGE[1] + _TOL:
            raise VantageError(f"view v={v:g} is outside Θ: v must lie in [{V_RANGE[0]:g}, {V_RANGE[1]:g}] degrees")
        object.__setattr__(self, "h", min(max(h, H_RANGE[0]), H_RANGE[1]))
        object.__setattr__(self, "v", min(max(v, V_RANGE[0]), V_RANGE[1]))

    @classmethod
    def parse(cls, text: str) -> Viewpoint:
        """Parse ``"h,v"`` (degrees), e.g. ``"30,15"`` or ``"-90,-45"``."""
        parts = [p.strip() for p in str(text).strip().strip("()[]").split(",")]
        if len(parts) != 2 or not all(parts):
            raise VantageError(f"malformed view {text!r}: write it as h,v in degrees, e.g. 30,15")
        try:
            h, v = float(parts[0]), float(parts[1])
        except ValueError:
            raise VantageError(f"malformed view {text!r}: write it as h,v in degrees, e.g. 30,15") from None
        return cls(h, v)

    @classmethod
    def from_unit(cls, nu: Sequence[float]) -> Viewpoint:
        """The viewpoint of normalized coordinates ν = (ν_h, ν_v) ∈ [0, 1]²."""
        nu_h, nu_v = float(nu[0]), float(nu[1])
        if not (-_TOL <= nu_h <= 1 + _TOL and -_TOL <= nu_v <= 1 + _TOL):
            raise VantageError(f"normalized view ({nu_h:g}, {nu_v:g}) is outside [0, 1]²")
        span_h = H_RANGE[1] - H_RANGE[0]
        span_v = V_RANGE[1] - V_RANGE[0]
        return cls((nu_h - 0.5) * span_h, (nu_v - 0.5) * span_v)

    def to_unit(self) -> tuple[float, float]:
        """Normalized coordinates ν = (h/180 + 0.5, v/90 + 0.5) ∈ [0, 1]²."""
        span_h = H_RANGE[1] - H_RANGE[0]
        span_v = V_RANGE[1] - V_RANGE[0]
        return (self.h / span_h + 0.5, self.v / span_v + 0.5)

    def as_list(self) -> list[float]:
        return [float(self.h), float(self.v)]

    def __str__(self) -> str:
        return f"{self.h:g},{self.v:g}"


DEFAULT_VIEW = Viewpoint(0.0, 0.0)


# --------------------------------------------------------------------------- view sets


def grid67() -> list[Viewpoint]:
    """The reference test set Θ_test: 67 views, rows of constant v (README: "The viewpoint space Θ")."""
    views = [Viewpoint(-90, -40), Viewpoint(0, -45), Viewpoint(90, -40)]
    views += [Viewpoint(h, -30) for h in (-90, -45, 0, 45, 90)]
    views += [Viewpoint(h, -15) for h in range(-90, 91, 30)]
    for v in (0, 15, 30, 45):
        views += [Viewpoint(h, v) for h in range(-90, 91, 15)]
    return views


def uniform_grid(n_h: int, n_v: int) -> list[Viewpoint]:
    """An n_h × n_v grid spanning Θ corner to corner (one point is the centre of its axis)."""
    if n_h < 1 or n_v < 1:
        raise VantageError(f"grid {n_h}x{n_v} is empty: give at least 1x1, e.g. grid:5x3")
    hs = np.linspace(*H_RANGE, n_h) if n_h > 1 else np.array([0.0])
    vs = np.linspace(*V_RANGE, n_v) if n_v > 1 else np.array([0.0])
    return [Viewpoint(float(h), float(v)) for v in vs for h in hs]


def random_views(n: int, seed: int) -> list[Viewpoint]:
    """n views drawn uniformly over Θ with a seeded generator."""
    if n < 1:
        raise VantageError(f"random:{n} asks for no views: give a positive count, e.g. random:8")
    rng = np.random.default_rng(seed)
    nu = rng.random((n, 2))
    return [Viewpoint.from_unit(row) for row in nu]


def parse_views(text: str) -> list[Viewpoint]:
    """Parse ``"h,v;h,v;…"`` into viewpoints."""
    items = [item for item in str(text).split(";") if item.strip()]
    if not items:
        raise VantageError(f"no views in {text!r}: write views as h,v;h,v, e.g. 0,0;30,15")
    return [Viewpoint.parse(item) for item in items]


_GRID_RE = re.compile(r"^grid:(\d+)x(\d+)$")
_RANDOM_RE = re.compile(r"^random:(\d+)$")
VIEW_SET_HELP = "default, grid67, grid:NxM, random:N (with --seed), or 'h,v;h,v;…'"


def resolve_view_set(spec: str, seed: int = 0) -> list[Viewpoint]:
    """A named view set: ``default``, ``grid67``, ``grid:NxM``, ``random:N`` or ``"h,v;…"``."""
    name = str(spec).strip()
    if name == "default":
        return [DEFAULT_VIEW]
    if name == "grid67":
        return grid67()
    if match := _GRID_RE.match(name):
        return uniform_grid(int(match[1]), int(match[2]))
    if match := _RANDOM_RE.match(name):
        return random_views(int(match[1]), seed)
    if re.match(r"^[a-z_]+(:|$)", name):
        raise VantageError(f"unknown view set {spec!r}: use {VIEW_SET_HELP}")
    return parse_views(name)


# --------------------------------------------------------------------------- camera poses


@dataclass(frozen=True)
class CameraPose:
    """A camera pose in the world frame, MuJoCo convention (the camera looks along its -z)."""

    pos: tuple[float, float, float]
    quat_wxyz: tuple[float, float, float, float]

    def as_dict(self) -> dict[str, list[float]]:
        """JSON-ready; rounded to 1e-12 so that exact zeros print as 0.0, not as 1e-17."""
        return {"pos": _rounded(self.pos), "quat_wxyz": _rounded(self.quat_wxyz)}


def _rounded(values: Iterable[float]) -> list[float]:
    return [round(float(x), 12) + 0.0 for x in values]


def _canonical_quat(quat_wxyz: Iterable[float]) -> tuple[float, float, float, float]:
    q = np.asarray(list(quat_wxyz), dtype=float)
    q = q / np.linalg.norm(q)
    if q[0] < 0:
        q = -q
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def rotate_about(pose: CameraPose, pivot: Sequence[float], axis: Sequence[float], angle_deg: float) -> CameraPose:
    """Rigidly rotate a camera pose by ``angle_deg`` about the world line (pivot, axis)."""
    rot = Rotation.from_rotvec(np.radians(angle_deg) * np.asarray(axis, dtype=float))
    centre = np.asarray(pivot, dtype=float)
    pos = rot.apply(np.asarray(pose.pos, dtype=float) - centre) + centre
    w, x, y, z = pose.quat_wxyz
    orient = rot * Rotation.from_quat([x, y, z, w])
    qx, qy, qz, qw = orient.as_quat()
    return CameraPose(tuple(float(c) for c in pos), _canonical_quat((qw, qx, qy, qz)))


@dataclass(frozen=True)
class CameraRig:
    """A default camera pose and the two pivots that define Θ around it."""

    default: CameraPose
    pivot_v: tuple[float, float, float] = (0.0, 0.0, 0.85)
    pivot_h: tuple[float, float, float] = (0.0, 0.0, 1.35)

    def rotate(self, pose: CameraPose, dv: float, dh: float) -> CameraPose:
        """Rotate ``pose`` by dv about world +y through pivot_v, then dh about world +z through pivot_h."""
        pose = rotate_about(pose, self.pivot_v, (0.0, 1.0, 0.0), dv)
        return rotate_about(pose, self.pivot_h, (0.0, 0.0, 1.0), dh)

    def pose_for(self, view: Viewpoint) -> CameraPose:
        """The camera pose of viewpoint θ: the default pose rotated by (v, h)."""
        return self.rotate(self.default, view.v, view.h)


# --------------------------------------------------------------------------- moving camera


@dataclass(frozen=True)
class CameraPath:
    """A moving camera: start at ``start``, then rotate again by (dv, dh) degrees every control step.

    The increments compose with the current pose (as in the reference code), so after k steps
    the camera is ``rig.rotate`` applied k times to the start pose.
    """

    dv: float
    dh: float
    start: Viewpoint = DEFAULT_VIEW
    name: str = ""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.dv) and math.isfinite(self.dh)):
            raise VantageError(f"path step ({self.dv}, {self.dh}) is not finite: give dv,dh in degrees per step")
        if self.dv == 0 and self.dh == 0:
            raise VantageError("a dynamic path with dv = dh = 0 does not move: give a non-zero step")

    def first_pose(self, rig: CameraRig) -> CameraPose:
        return rig.pose_for(self.start)

    def next_pose(self, rig: CameraRig, pose: CameraPose) -> CameraPose:
        """The pose one control step after ``pose``."""
        return rig.rotate(pose, self.dv, self.dh)

    def poses(self, rig: CameraRig, steps: int) -> list[CameraPose]:
        """The first ``steps`` poses: index 0 is the start, index k is after k steps."""
        out = [self.first_pose(rig)]
        for _ in range(steps - 1):
            out.append(self.next_pose(rig, out[-1]))
        return out

    def label(self) -> str:
        return self.name or f"dv={self.dv:+g},dh={self.dh:+g}"


REFERENCE_PATHS: tuple[CameraPath, ...] = tuple(
    CameraPath(dv, dh, name=f"path{i}")
    for i, (dv, dh) in enumerate([(0.1, 0.0), (0.0, 0.2), (0.1, 0.2), (-0.1, 0.2), (0.1, -0.2), (-0.1, -0.2)])
)


def parse_path(text: str) -> CameraPath:
    """Parse a custom path ``"dv,dh"`` or ``"dv,dh@h,v"`` (step in degrees, optional start view)."""
    body, _, start = str(text).partition("@")
    parts = [p.strip() for p in body.split(",")]
    try:
        dv, dh = (float(p) for p in parts)
    except ValueError:
        raise VantageError(f"malformed path {text!r}: write it as dv,dh or dv,dh@h,v, e.g. 0.1,0.2") from None
    return CameraPath(dv, dh, start=Viewpoint.parse(start) if start else DEFAULT_VIEW, name=str(text))
