"""What a study holds: its config (camera rig, optimizer) and its trials."""

from __future__ import annotations

from dataclasses import dataclass

from pydantic import BaseModel, ConfigDict, Field

from vantage.optim.strategies import StrategyConfig
from vantage.viewpoints import CameraPose, CameraRig, Viewpoint

MANUAL = "manual"  # strategy name of observations at views the user chose


class RigConfig(BaseModel):
    """The camera rig of a study: default pose and the two pivots of Θ (world frame)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    pos: tuple[float, float, float]
    quat_wxyz: tuple[float, float, float, float]
    pivot_v: tuple[float, float, float] = (0.0, 0.0, 0.85)
    pivot_h: tuple[float, float, float] = (0.0, 0.0, 1.35)

    @classmethod
    def from_rig(cls, rig: CameraRig) -> RigConfig:
        """The config of ``rig`` (its default pose and pivots)."""
        return cls(pos=rig.default.pos, quat_wxyz=rig.default.quat_wxyz, pivot_v=rig.pivot_v, pivot_h=rig.pivot_h)

    def rig(self) -> CameraRig:
        """The camera rig this config describes."""
        return CameraRig(CameraPose(self.pos, self.quat_wxyz), pivot_v=self.pivot_v, pivot_h=self.pivot_h)


class StudyConfig(BaseModel):
    """What a study stores as its config (validated; unknown keys are an error)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    task: str | None = None
    rig: RigConfig
    optimizer: StrategyConfig = Field(default_factory=StrategyConfig)


@dataclass(frozen=True)
class Trial:
    """One suggestion with its outcome (if any)."""

    id: int
    view: Viewpoint
    strategy: str
    round: int
    group: int
    state: str
    successes: int | None
    trials: int | None

    @property
    def success_rate(self) -> float | None:
        """successes / trials, or None before an observation."""
        return None if self.trials is None or self.successes is None else self.successes / self.trials

    def as_dict(self, rig: CameraRig | None = None) -> dict[str, object]:
        """The trial as JSON-able data; with ``rig``, also the camera pose of its view."""
        out: dict[str, object] = {
            "id": self.id,
            "view": self.view.as_list(),
            "state": self.state,
            "strategy": self.strategy,
            "round": self.round,
            "group": self.group,
            "successes": self.successes,
            "trials": self.trials,
            "success_rate": self.success_rate,
        }
        if rig is not None:
            out["camera"] = rig.pose_for(self.view).as_dict()
        return out
