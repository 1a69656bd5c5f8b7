"""An evaluation's results: per-camera counts, every rollout's outcome, and the mean over cameras with
the interval of its scene design."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from vantage.intervals import Interval, SceneDesign, over_views, rollout_outcomes

if TYPE_CHECKING:
    pass


@dataclass
class CameraResult:
    camera: str
    view: list[float] | None
    successes: int
    trials: int

    @property
    def rate(self) -> float:
        return self.successes / self.trials if self.trials else float("nan")

    def as_dict(self) -> dict[str, Any]:
        return {**asdict(self), "rate": self.rate}


@dataclass
class Evaluation:
    """Per-camera results and their mean with its binomial standard error."""

    cameras: list[CameraResult]
    settings: dict[str, Any]
    step_seconds: dict[str, float]
    rollouts: list[dict[str, Any]] = field(default_factory=list)  # per rollout: camera, index, success, steps

    @property
    def mean(self) -> float:
        return float(np.mean([c.rate for c in self.cameras]))

    @property
    def scenes(self) -> SceneDesign:
        return self.settings.get("scenes", "shared")  # an evaluation recorded before designs had shared scenes

    def interval(self) -> Interval:
        """The mean with the standard error and 95% interval of its scene design (:mod:`vantage.intervals`)."""
        return over_views(rollout_outcomes(self.rollouts), self.scenes)

    @property
    def stderr(self) -> float:
        return self.interval().stderr

    def as_dict(self) -> dict[str, Any]:
        interval = self.interval()
        return {
            "mean": self.mean,
            "stderr": interval.stderr,
            "interval": interval.as_dict(),
            "cameras": [c.as_dict() for c in self.cameras],
            "settings": self.settings,
            "step_seconds": self.step_seconds,
            "rollouts": self.rollouts,
        }
