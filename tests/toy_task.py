"""A task that no module of the package knows: one file registers it with its expert, and it works everywhere."""

from __future__ import annotations

from vantage.sim.experts import LiftExpert
from vantage.sim.tasks import TaskSpec, get_task, register_task


class PatientLiftExpert(LiftExpert):
    """Lift's expert, lifting the cube at a quarter of the speed."""

    lift_speed_m = LiftExpert.lift_speed_m / 4


PATIENT_LIFT = register_task(TaskSpec("PatientLift", "Lift", get_task("Lift").rig, horizon=160,
                                   expert="toy_task:PatientLiftExpert"))  # fmt: skip
