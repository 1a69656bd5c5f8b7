"""What a study holds: its config (camera rig, optimizer) and its trials."""

from __future__ import annotations

from dataclasses import dataclass, field

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from vantage.optim.observations import ViewResult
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
    #: the views φ each candidate is evaluated at (h, v in degrees); set, results may be told per view
    objective_views: tuple[tuple[float, float], ...] | None = None

    @field_validator("objective_views")
    @classmethod
    def _distinct_views_in_theta(cls, views: tuple[tuple[float, float], ...] | None):
        if views is None:
            return None
        if not views:
            raise ValueError("give at least one objective view, e.g. grid67 or '0,0;30,15'")
        parsed = [Viewpoint(h, v).as_list() for h, v in views]  # checks each lies in Θ
        if len({tuple(v) for v in parsed}) != len(parsed):
            raise ValueError("an objective view is listed twice: give each view once")
        return tuple((h, v) for h, v in parsed)

    @model_validator(mode="after")
    def _composite_needs_views(self) -> StudyConfig:
        if self.optimizer.model == "composite" and self.objective_views is None:
            raise ValueError("the composite model needs the objective views: give --objective-views (e.g. grid67)")
        return self

    def objective_viewpoints(self) -> list[Viewpoint] | None:
        """The objective views as viewpoints (None when the study has none)."""
        return None if self.objective_views is None else [Viewpoint(h, v) for h, v in self.objective_views]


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
    #: per objective view, when the result was told per view (its sums are successes / trials)
    per_view: tuple[ViewResult, ...] = field(default=())
    #: the views already chosen when this one was suggested (a set study's S): its fine-tune trains on
    #: D0 ∪ D_S ∪ D_view
    context: tuple[Viewpoint, ...] = field(default=())

    @property
    def finetune_views(self) -> tuple[Viewpoint, ...]:
        """The views whose data the trial's fine-tune adds to D0: the context, then its own view."""
        return (*self.context, self.view)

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
        if self.per_view:
            out["per_view"] = [r.as_dict() for r in self.per_view]
        if self.context:
            out["context"] = [v.as_list() for v in self.context]
            out["finetune_views"] = [v.as_list() for v in self.finetune_views]
        if rig is not None:
            out["camera"] = rig.pose_for(self.view).as_dict()
        return out
