"""Where each rollout starts: the scene seed of rollout *i* from camera *c* (per-view or shared scenes),
the camera's identity, and the noise on an executed camera placement."""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np

from vantage.errors import SettingError, VantageError
from vantage.intervals import SceneDesign, check_design
from vantage.viewpoints import H_RANGE, V_RANGE, CameraPath, Viewpoint

if TYPE_CHECKING:
    pass


EVAL_SEED_BASE = 1_000_000_000


NoiseKind = Literal["gaussian", "uniform"]


@dataclass(frozen=True)
class PlacementNoise:
    """Noise on the executed camera placement, in degrees on (h, v), clipped to Θ."""

    scale_deg: float
    kind: NoiseKind = "gaussian"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.scale_deg) and self.scale_deg >= 0):
            raise SettingError("noise_deg", self.scale_deg, "give a non-negative number of degrees")
        if self.kind not in ("gaussian", "uniform"):
            raise VantageError(f"unknown noise {self.kind!r}: use gaussian or uniform")

    def perturb(self, view: Viewpoint, rng: np.random.Generator) -> Viewpoint:
        if self.scale_deg == 0:
            return view
        if self.kind == "gaussian":
            dh, dv = rng.normal(0.0, self.scale_deg, 2)
        else:
            dh, dv = rng.uniform(-self.scale_deg, self.scale_deg, 2)
        return Viewpoint(float(np.clip(view.h + dh, *H_RANGE)), float(np.clip(view.v + dv, *V_RANGE)))


Camera = Viewpoint | CameraPath


def camera_identity(camera: Camera) -> str:
    """What names a camera in its scenes' seeds: the view, or the path's start, step and name."""
    if isinstance(camera, Viewpoint):
        return f"view {camera.h:.6f},{camera.v:.6f}"
    return f"path {camera.dv:.6f},{camera.dh:.6f} from {camera.start.h:.6f},{camera.start.v:.6f} {camera.name}"


def scene_seed(seed: int, rollout: int, camera: Camera | None = None, scenes: SceneDesign = "per_view") -> int:
    """The initial scene of rollout ``rollout`` from ``camera``, the same for every policy.

    Per-view scenes: ``EVAL_SEED_BASE`` + a 30-bit digest of (seed, camera, rollout), so every camera of
    an evaluation gets scenes of its own. Shared scenes: ``EVAL_SEED_BASE + seed·100000 + rollout`` at
    every camera (the protocol before version 2). Both lie at or above ``EVAL_SEED_BASE``, never a
    demonstration's seed.
    """
    if check_design(scenes) == "shared":
        return EVAL_SEED_BASE + seed * 100_000 + rollout
    if camera is None:
        raise VantageError("per-view scenes need the camera: give scene_seed its camera")
    digest = hashlib.sha256(f"{seed}|{camera_identity(camera)}|{rollout}".encode()).digest()
    return EVAL_SEED_BASE + int.from_bytes(digest[:8], "big") % (1 << 30)
