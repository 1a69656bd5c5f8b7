"""What an evaluation measures, as one object: the task, rollouts per camera, the scene seed and design,
the horizon, the images, placement noise and the control path. Its results depend on these, the policy
and the cameras alone; how the rollouts are spread (workers, lockstep environments, a spool, videos)
is the caller's business and is passed beside it."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

from vantage.errors import SettingError, VantageError
from vantage.evaluation.scenes import PlacementNoise
from vantage.intervals import SceneDesign, check_design
from vantage.sim.scenery import FIXED_SCENERY, Scenery
from vantage.sim.tasks import get_task

if TYPE_CHECKING:
    from vantage.sim.env import ControlPath


@dataclass(frozen=True)
class EvaluationProtocol:
    """How success is measured: ``rollouts`` per camera on ``task``, their scenes drawn from ``seed`` by the
    scene design ``scenes`` (:func:`~vantage.evaluation.scenes.scene_seed`), each stopped at success or
    after ``horizon`` steps (default: the task's), from ``image_size`` px frames; ``noise`` perturbs each
    executed static camera placement; ``control`` is the environments' step (``lean`` or ``robosuite``,
    identical physics and images); ``scenery`` how the scenes look (randomized: each rollout's arena
    textures and lights drawn from its scene seed, :mod:`vantage.sim.scenery`)."""

    task: str
    rollouts: int
    seed: int = 0
    scenes: SceneDesign = "per_view"
    horizon: int | None = None
    image_size: int = 84
    noise: PlacementNoise | None = None
    control: ControlPath = "lean"
    scenery: Scenery = FIXED_SCENERY

    def __post_init__(self) -> None:
        get_task(self.task)  # one line naming the tasks
        if self.rollouts < 1:
            raise SettingError("rollouts", self.rollouts, "give at least 1")
        if self.horizon is not None and self.horizon < 1:
            raise SettingError("horizon", self.horizon, "give at least 1 step")
        try:
            check_design(self.scenes)
        except ValueError as exc:
            raise VantageError(str(exc)) from None

    @property
    def steps(self) -> int:
        """Steps a rollout may take: ``horizon``, else the task's."""
        return self.horizon or get_task(self.task).horizon

    def record(self) -> dict[str, Any]:
        """The protocol as an evaluation's settings record (plain data; a fixed scenery's records as before)."""
        return {"task": self.task, "rollouts": self.rollouts, "seed": self.seed, "horizon": self.steps,
                "image_size": self.image_size, "noise": asdict(self.noise) if self.noise else None,
                "control": self.control, "scenes": self.scenes, **self.scenery.record_fields()}  # fmt: skip


@dataclass(frozen=True)
class Videos:
    """Record the first ``rollouts`` rollouts of every camera as MP4s in ``folder``."""

    folder: str
    rollouts: int = 1
