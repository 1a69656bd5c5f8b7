"""Task registry: the robosuite environments Vantage runs, with their default camera and pivots.

Pure data (no simulator import), so the optimizer and the real-robot CLI can use a task's
camera rig without MuJoCo. The default ``agentview`` poses are robosuite 1.5's own; a test
checks them against a live environment.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from vantage.errors import VantageError
from vantage.viewpoints import CameraPose, CameraRig

_AGENTVIEW_QUAT = (0.653, 0.271, 0.271, 0.653)


@dataclass(frozen=True)
class TaskSpec:
    """One manipulation task: robosuite env name, robot, camera rig and rollout horizon."""

    name: str
    env_name: str
    rig: CameraRig
    horizon: int
    robot: str = "Panda"
    camera: str = "agentview"
    control_freq: int = 20
    env_kwargs: dict = field(default_factory=dict)


def _rig(pos: tuple[float, float, float]) -> CameraRig:
    # The paper's public reference code uses the same pivots for every task (README: "The viewpoint space Θ").
    return CameraRig(CameraPose(pos, _AGENTVIEW_QUAT), pivot_v=(0.0, 0.0, 0.85), pivot_h=(0.0, 0.0, 1.35))


TASKS: dict[str, TaskSpec] = {
    spec.name: spec
    for spec in (
        TaskSpec("Lift", "Lift", _rig((0.5, 0.0, 1.35)), horizon=200),
        TaskSpec("PickPlaceCan", "PickPlaceCan", _rig((1.0, 0.0, 1.75)), horizon=400),
        TaskSpec("NutAssemblySquare", "NutAssemblySquare", _rig((0.5, 0.0, 1.35)), horizon=400),
    )
}


def get_task(name: str) -> TaskSpec:
    """The registered task called ``name`` (exact robosuite spelling)."""
    try:
        return TASKS[name]
    except KeyError:
        raise VantageError(f"unknown task {name!r}: choose one of {', '.join(TASKS)}") from None
