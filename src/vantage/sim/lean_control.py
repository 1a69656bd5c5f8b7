"""robosuite's control substeps without their bookkeeping: the same floating-point operations, fewer lookups.

A robosuite control step at 20 Hz runs 25 physics substeps, and before each one the robot's
controllers recompute their torques from the current state (robosuite 1.5, ``BASIC`` composite
controller: an ``OSC_POSE`` arm and a ``GRIP`` gripper). Measured on Lift, about 80% of a step's
time goes there and only about 16% into MuJoCo's ``mj_step1``/``mj_step2``; most of the 80% is
Python bookkeeping that gives the same answer every substep: the action-space size rebuilt from
every part (three times a substep, for two assertions), site ids looked up by name, Jacobians
allocated and filled twice, a gripper's control range restacked.

:func:`install_lean_control` replaces, on one environment, the substeps *between* actions with a
path that performs exactly robosuite's arithmetic (the same MuJoCo calls, the same NumPy
operations in the same order, robosuite's own compiled ``opspace_matrices``, ``nullspace_torques``
and ``orientation_error``, fed arrays of the memory layout robosuite feeds them) on ids and arrays
resolved once per model and set of controllers: Jacobian buffers reused, consecutive joint indices
read as slices instead of gathered, ``np.clip``'s max-then-min called without its Python wrapper.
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
    """The robosuite classes the lean path stands in for, and its compiled control maths."""

    composite: type
    osc: type
    grip: type
    fixed_base: type
    opspace_matrices: Callable[..., Any]
    nullspace_torques: Callable[..., Any]
    orientation_error: Callable[..., Any]


@functools.cache
def _robosuite() -> _Robosuite:
    """Imported on first use, so that importing Vantage's simulator module does not import robosuite."""
    from robosuite.controllers.composite.composite_controller import CompositeController
    from robosuite.controllers.parts.arm.osc import OperationalSpaceController
    from robosuite.controllers.parts.gripper.simple_grip import SimpleGripController
    from robosuite.robots.fixed_base_robot import FixedBaseRobot
    from robosuite.utils.control_utils import nullspace_torques, opspace_matrices, orientation_error

    return _Robosuite(
        CompositeController,
        OperationalSpaceController,
        SimpleGripController,
        FixedBaseRobot,
        opspace_matrices,
        nullspace_torques,
        orientation_error,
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
        self.qpos_index = as_slice(part.qpos_index)
        self.qvel_index = as_slice(part.qvel_index)
        self.mass = np.ndarray(shape=(model.nv, model.nv), dtype=np.float64, order="C")
        # the memory order robosuite's gather self.mass[i, :][:, i] gives (Fortran): numba compiles
        # opspace_matrices once per layout, and another layout's code rounds differently
        gathered = self.mass[part.qvel_index, :][:, part.qvel_index]
        self.mass_order = "F" if gathered.flags.f_contiguous else "C"
        # mj_jacSite overwrites every entry of its outputs, so one set of buffers serves every substep
        self.jacp, self.jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
        self.base_jacp, self.base_jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
        joints = len(part.qvel_index)
        self.J_pos, self.J_ori, self.J_full = np.zeros((3, joints)), np.zeros((3, joints)), np.zeros((6, joints))

    def torques(self, raw_model: Any, raw_data: Any, origin_pos: np.ndarray, origin_ori: np.ndarray) -> np.ndarray:
        """The arm's torques: robosuite's ``OperationalSpaceController.update`` and ``run_controller``.

        Only the torques (and the ``new_update`` flag) are written back to the controller: the state
        ``update()`` caches (reference pose and velocity, Jacobians, joint state, mass matrix) is
        recomputed by robosuite's own ``update()`` at the next action before anything reads it, so
        here it lives in this plan's buffers and in views of the simulation's arrays.
        """
        rs = _robosuite()
        c = self.part
        qvel = raw_data.qvel
        joints = self.qvel_index
        # update(): reference site pose, velocity and Jacobians (robosuite's get_site_jac*/xvel*).
        jacp, jacr = self.jacp, self.jacr
        mujoco.mj_jacSite(raw_model, raw_data, jacp, jacr, self.ref_id)  # each as robosuite's separate calls give
        ref_pos = raw_data.site_xpos[self.ref_id]
        ref_ori_mat = raw_data.site_xmat[self.ref_id].reshape([3, 3])
        ref_pos_vel = np.dot(jacp, qvel)
        ref_ori_vel = np.dot(jacr, qvel)
        J_pos, J_ori, J_full = self.J_pos, self.J_ori, self.J_full
        J_pos[:, :] = jacp[:, joints]
        J_ori[:, :] = jacr[:, joints]
        J_full[:3] = J_pos  # robosuite's np.vstack([J_pos, J_ori]), into a buffer of the same layout
        J_full[3:] = J_ori
        mujoco.mj_fullM(raw_model, self.mass, raw_data.qM)
        if isinstance(joints, slice):  # robosuite's gather, as a copy in the order the gather gives
            mass_matrix = np.array(self.mass[joints, joints], order=self.mass_order)
        else:
            mass_matrix = self.mass[joints, :][:, joints]
        # run_controller()
        if c.input_ref_frame == "base":
            desired_world_pos = origin_pos + np.dot(origin_ori, c.goal_pos)
            desired_world_ori = np.dot(origin_ori, c.goal_ori)
        else:
            desired_world_pos = c.goal_pos
            desired_world_ori = c.goal_ori
        ori_error = rs.orientation_error(desired_world_ori, ref_ori_mat)
        position_error = desired_world_pos - ref_pos
        base_jacp, base_jacr = self.base_jacp, self.base_jacr
        mujoco.mj_jacSite(raw_model, raw_data, base_jacp, base_jacr, self.base_id)
        vel_pos_error = -(ref_pos_vel - np.dot(base_jacp, qvel))
        desired_force = np.multiply(position_error, c.kp[0:3]) + np.multiply(vel_pos_error, c.kd[0:3])
        vel_ori_error = -(ref_ori_vel - np.dot(base_jacr, qvel))
        desired_torque = np.multiply(ori_error, c.kp[3:6]) + np.multiply(vel_ori_error, c.kd[3:6])
        lambda_full, lambda_pos, lambda_ori, nullspace_matrix = rs.opspace_matrices(mass_matrix, J_full, J_pos, J_ori)
        if c.uncoupling:
            decoupled_wrench = np.concatenate([np.dot(lambda_pos, desired_force), np.dot(lambda_ori, desired_torque)])
        else:
            decoupled_wrench = np.dot(lambda_full, np.concatenate([desired_force, desired_torque]))
        torques = np.dot(J_full.T, decoupled_wrench) + raw_data.qfrc_bias[joints]
        # robosuite's joint_pos / joint_vel are copies: the same numbers, in arrays of the same layout
        torques += rs.nullspace_torques(
            mass_matrix, nullspace_matrix, c.initial_joint, raw_data.qpos[self.qpos_index], qvel[joints]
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
            # CompositeController.update_state: the arm's base frame (robosuite stores copies in the
            # controller; its next update_state, at the next action, replaces them)
            origin_pos = raw_data.site_xpos[arm.base_id]
            origin_ori = raw_data.site_xmat[arm.base_id].reshape([3, 3])
            applied = arm.torques(raw_model, raw_data, origin_pos, origin_ori)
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
