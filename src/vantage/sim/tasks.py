"""Task registry: the robosuite environments Vantage runs, with their default camera, pivots and expert.

Pure data (no simulator import), so the optimizer and the real-robot CLI can use a task's
camera rig without MuJoCo. The default ``agentview`` poses are robosuite 1.5's own; a test
checks them against a live environment. Each task names its scripted expert as ``module:Class``
(imported only when demonstrations are recorded), so a task and its expert cannot drift apart, and a
new task is one module that calls :func:`register_task` (its expert in the same file or another).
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
    #: the scripted expert that records its demonstrations, as ``module:Class`` (a
    #: :class:`~vantage.sim.experts.PhaseExpert` subclass taking the environment); None: no expert
    expert: str | None = None


def _rig(pos: tuple[float, float, float]) -> CameraRig:
    # The paper's public reference code uses the same pivots for every task (README: "The viewpoint space Θ").
    return CameraRig(CameraPose(pos, _AGENTVIEW_QUAT), pivot_v=(0.0, 0.0, 0.85), pivot_h=(0.0, 0.0, 1.35))


_EXPERTS = "vantage.sim.experts"

TASKS: dict[str, TaskSpec] = {}


def register_task(spec: TaskSpec) -> TaskSpec:
    """Make ``spec`` available by its name to configs, the CLI and every job; a name taken is refused."""
    known = TASKS.get(spec.name)
    if known is not None and known != spec:
        raise VantageError(f"task name {spec.name!r} is taken: register the new task under another name")
    TASKS[spec.name] = spec
    return spec


_BUILT_IN = (
    TaskSpec("Lift", "Lift", _rig((0.5, 0.0, 1.35)), horizon=200, expert=f"{_EXPERTS}:LiftExpert"),
    TaskSpec("PickPlaceCan", "PickPlaceCan", _rig((1.0, 0.0, 1.75)), 400, expert=f"{_EXPERTS}:PickPlaceCanExpert"),
    TaskSpec("NutAssemblySquare", "NutAssemblySquare", _rig((0.5, 0.0, 1.35)), 400,
             expert=f"{_EXPERTS}:NutAssemblySquareExpert"),
)  # fmt: skip
for _spec in _BUILT_IN:
    register_task(_spec)


def get_task(name: str) -> TaskSpec:
    """The registered task called ``name`` (exact robosuite spelling)."""
    try:
        return TASKS[name]
    except KeyError:
        raise VantageError(f"unknown task {name!r}: choose one of {', '.join(TASKS)}") from None
