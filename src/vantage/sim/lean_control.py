"""robosuite's control substeps without their bookkeeping: the same floating-point operations, fewer lookups.

A robosuite control step at 20 Hz runs 25 physics substeps, and before each one the robot's
controllers recompute their torques from the current state (robosuite 1.5, ``BASIC`` composite
controller: an ``OSC_POSE`` arm and a ``GRIP`` gripper). Measured on Lift, about 80% of a step's
time goes there and only about 16% into MuJoCo's ``mj_step1``/``mj_step2``; most of the 80% is
Python bookkeeping that gives the same answer every substep: the action-space size rebuilt from
every part (three times a substep, for two assertions), site ids looked up by name, Jacobians
allocated and filled twice, a gripper's control range restacked.

:func:`install_lean_control` replaces, on one environment, the substeps *between* actions with a
path that performs exactly robosuite's arithmetic: the same MuJoCo calls, then the arm's law in one
compiled call (:mod:`vantage.sim.osc_kernel`: the same operations in the same order, robosuite's own
compiled ``opspace_matrices``, ``nullspace_torques`` and ``orientation_error``, fed arrays of the
memory layouts robosuite feeds them), on ids and buffers resolved once per model and set of
controllers, and ``np.clip``'s max-then-min called without its Python wrapper.
It computes only what changes between actions: the arms' torques (a simple gripper's command
depends on its goal alone, so ``ctrl`` already holds it), and it writes back to the controller
only the torques, since robosuite's own ``update()`` recomputes the state a controller caches
before anything reads it. The substep at which a new action arrives still runs robosuite's own
code, so goals, interpolators and proprioceptive histories are robosuite's. Physics are therefore
bit-identical (a test steps a stock and a lean environment side by side and compares every state
and ``ctrl``); anything the lean path does not know (another composite
controller, an interpolator, a mobile base, full physics) is left to robosuite untouched.
"""

from __future__ import annotations

import functools
import types
from collections.abc import Callable
from typing import Any, NamedTuple

import mujoco
import numpy as np

__all__ = ["install_lean_control", "lean_control_supported"]


class _Robosuite(NamedTuple):
    """The robosuite classes the lean path stands in for."""

    composite: type
    osc: type
    grip: type
    fixed_base: type


@functools.cache
def _osc_kernel() -> Callable[..., np.ndarray]:
    """The compiled OSC arm law, imported on first use (its module imports robosuite and numba)."""
    from vantage.sim.osc_kernel import osc_arm_torques

    return osc_arm_torques


@functools.cache
def _robosuite() -> _Robosuite:
    """Imported on first use, so that importing Vantage's simulator module does not import robosuite."""
    from robosuite.controllers.composite.composite_controller import CompositeController
    from robosuite.controllers.parts.arm.osc import OperationalSpaceController
    from robosuite.controllers.parts.gripper.simple_grip import SimpleGripController
    from robosuite.robots.fixed_base_robot import FixedBaseRobot

    return _Robosuite(
        CompositeController,
        OperationalSpaceController,
        SimpleGripController,
        FixedBaseRobot,
    )


def _unsupported_reason(env: Any) -> str | None:
    """Why the lean path cannot stand in for this environment's substeps, or None if it can."""
    rs = _robosuite()
    if not getattr(env, "lite_physics", False):
        return "full physics (lite_physics off) forwards the model inside every controller update"
    for robot in env.robots:
        if type(robot) is not rs.fixed_base:
            return f"robot {type(robot).__name__} is not a fixed-base robot"
        controller = robot.composite_controller
        if type(controller) is not rs.composite:
            return f"composite controller {type(controller).__name__} is not BASIC"
        for name, part in controller.part_controllers.items():
            if type(part) is rs.osc:
                if part.interpolator_pos is not None or part.interpolator_ori is not None:
                    return f"arm {name} interpolates its goal"
                if part.input_ref_frame not in ("base", "world") or part.num_ref_sites != 1:
                    return f"arm {name} has an unsupported reference"
                if not part.lite_physics:
                    return f"arm {name} forwards the model in its update"
            elif type(part) is rs.grip:
                if part.interpolator is not None:
                    return f"gripper {name} interpolates its goal"
            else:
                return f"part {name} is a {type(part).__name__}"
    return None


def lean_control_supported(env: Any) -> bool:
    """Whether :func:`install_lean_control` would take over this robosuite environment's substeps."""
    return _unsupported_reason(env) is None


def as_slice(index: Any) -> Any:
    """``index`` as a slice when it lists consecutive increasing positions (a view instead of a gather:
    the same numbers, without fancy indexing's copy), else unchanged."""
    positions = np.asarray(index)
    if positions.ndim != 1 or not len(positions) or positions.dtype.kind not in "iu":
        return index
    start = int(positions[0])
    if not np.array_equal(positions, np.arange(start, start + len(positions))):
        return index
    return slice(start, start + len(positions))


class _ArmPlan:
    """One OSC arm's ids and buffers, resolved against one simulation."""

    def __init__(self, part: Any, sim: Any) -> None:
        model = sim.model
        self.part = part
        self.ref_id = model.site_name2id(part.ref_name)
        self.base_id = model.site_name2id(f"{part.naming_prefix}{part.part_name}_center")
        self.joints = as_slice(part.qvel_index)
        self.qpos_index = np.asarray(part.qpos_index, dtype=np.int64)
        self.qvel_index = np.asarray(part.qvel_index, dtype=np.int64)
        self.mass = np.ndarray(shape=(model.nv, model.nv), dtype=np.float64, order="C")
        # the arm's block in the memory order robosuite's gather self.mass[i, :][:, i] gives (Fortran):
        # numba compiles opspace_matrices once per layout, and another layout's code rounds differently
        gathered = self.mass[part.qvel_index, :][:, part.qvel_index]
        self.mass_block = np.zeros(gathered.shape, order="F" if gathered.flags.f_contiguous else "C")
        # mj_jacSite overwrites every entry of its outputs, so one set of buffers serves every substep
        self.jacp, self.jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
        self.base_jacp, self.base_jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))

    def torques(self, raw_model: Any, raw_data: Any) -> np.ndarray:
        """The arm's torques: robosuite's ``OperationalSpaceController.update`` and ``run_controller``.

        MuJoCo fills the Jacobians and the mass matrix; :func:`vantage.sim.osc_kernel.osc_arm_torques`
        does the rest in one compiled call. Only the torques (and the ``new_update`` flag) are written
        back to the controller: the state ``update()`` caches (reference pose and velocity, Jacobians,
        joint state, mass matrix) is recomputed by robosuite's own ``update()`` at the next action
        before anything reads it.
        """
        c = self.part
        mujoco.mj_jacSite(raw_model, raw_data, self.jacp, self.jacr, self.ref_id)
        mujoco.mj_jacSite(raw_model, raw_data, self.base_jacp, self.base_jacr, self.base_id)
        mujoco.mj_fullM(raw_model, self.mass, raw_data.qM)
        joints = self.joints
        if isinstance(joints, slice):
            self.mass_block[...] = self.mass[joints, joints]
        else:
            self.mass_block[...] = self.mass[joints, :][:, joints]
        torques = _osc_kernel()(
            raw_data.site_xpos,
            raw_data.site_xmat,
            self.ref_id,
            self.base_id,
            self.jacp,
            self.jacr,
            self.base_jacp,
            self.base_jacr,
            raw_data.qpos,
            raw_data.qvel,
            raw_data.qfrc_bias,
            self.mass_block,
            self.qpos_index,
            self.qvel_index,
            c.goal_pos,
            c.goal_ori,
            c.kp,
            c.kd,
            c.input_ref_frame == "base",
            bool(c.uncoupling),
            c.initial_joint,
        )
        c.torques = torques
        c.new_update = True
        return torques


class _RobotPlan:
    """Everything one robot's between-action substep reads, resolved against one simulation.

    Only the arms are recomputed between actions. A simple gripper's command depends on its goal
    alone (``bias + weight · goal_qvel``, clipped), so the value robosuite's own code wrote into
    ``ctrl`` at the action's first substep is the one every later substep would write again.
    """

    def __init__(self, robot: Any, sim: Any) -> None:
        osc = _robosuite().osc
        self.arms: dict[str, _ArmPlan] = {}
        ranges = sim.model.actuator_ctrlrange
        self.actuators: dict[str, Any] = {}
        self.low: dict[str, np.ndarray] = {}
        self.high: dict[str, np.ndarray] = {}
        for name, part in robot.composite_controller.part_controllers.items():
            if not robot._enabled_parts.get(name, False) or type(part) is not osc:
                continue
            self.arms[name] = _ArmPlan(part, sim)
            index = as_slice(robot._ref_actuators_indexes_dict[name])
            self.actuators[name] = index
            self.low[name], self.high[name] = ranges[index, 0], ranges[index, 1]
        #: what the plan was resolved against: a reset that rebuilds the model or the controllers
        #: (robosuite makes new controllers at every reset) makes it stale
        self.model = sim.model._model
        self.parts = tuple(robot.composite_controller.part_controllers.values())

    def holds(self, robot: Any, sim: Any) -> bool:
        """Whether this plan was resolved against ``robot``'s current controllers and ``sim``'s model."""
        parts = tuple(robot.composite_controller.part_controllers.values())
        return (
            sim.model._model is self.model
            and len(parts) == len(self.parts)
            and all(a is b for a, b in zip(parts, self.parts, strict=True))
        )

    def substep(self, raw_model: Any, raw_data: Any) -> None:
        """robosuite's ``FixedBaseRobot.control(action, policy_step=False)`` for this robot."""
        for name, arm in self.arms.items():
            applied = arm.torques(raw_model, raw_data)
            # np.clip's arithmetic (the clip ufunc is max-then-min) without its Python wrapper
            raw_data.ctrl[self.actuators[name]] = np.minimum(np.maximum(applied, self.low[name]), self.high[name])


def install_lean_control(env: Any) -> bool:
    """Give ``env`` (a robosuite environment) the lean between-action substeps; False if it is not supported.

    The plan (site ids, index arrays, control ranges, the controller objects) is checked at every
    new action, after robosuite's own substep, and rebuilt when a reset replaced the model or the
    controllers, so it never holds stale ones.
    """
    if _unsupported_reason(env) is not None:
        return False
    stock_pre_action = type(env)._pre_action
    plans: list[_RobotPlan] = []

    def pre_action(self: Any, action: Any, policy_step: bool = False) -> None:
        if policy_step:
            stock_pre_action(self, action, policy_step)
            current = len(plans) == len(self.robots) and all(
                plan.holds(robot, self.sim) for plan, robot in zip(plans, self.robots, strict=True)
            )
            if not current:
                plans[:] = [_RobotPlan(robot, self.sim) for robot in self.robots]
            return
        raw_model, raw_data = self.sim.model._model, self.sim.data._data
        for plan in plans:
            plan.substep(raw_model, raw_data)

    env._pre_action = types.MethodType(pre_action, env)
    return True
