"""Scripted experts: demonstrators that read privileged simulator state (object poses) and act.

One class per task, each an :class:`~vantage.sim.env.Actor` bound to its environment when it is
made (:func:`make_expert`): ``reset`` reads the new scene, ``act`` returns the next 7-number action
for the BASIC composite controller
(OSC_POSE arm, deltas in the robot base frame, which is aligned with the world frame):
``[dx, dy, dz]`` × 0.05 m, an axis-angle rotation × 0.5 rad, and the gripper (+1 closes).

Each expert is a small state machine whose phases have readable names (``approach``,
``descend``, ``grasp``, ``lift``, …). Every phase servoes the gripper towards a target pose with a
speed limit, so trajectories are short, smooth and deterministic: the same scene gives the same
actions. Once the task succeeds the expert holds still. The experts read the scene only through
:class:`~vantage.sim.env.ViewpointEnv`'s readings (grip site, fingers, named bodies and sites,
placement goals); thresholds are named class attributes whose names end in their unit.

Episodes are recorded by :func:`vantage.data.demos.record_episode` (robomimic's convention: the
simulator state *before* each action, so T states for T actions).
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np
from scipy.spatial.transform import Rotation

from vantage.errors import VantageError
from vantage.sim.env import ViewpointEnv
from vantage.sim.tasks import TASKS, get_task

POS_SCALE = 0.05  # metres per unit of position action
ROT_SCALE = 0.5  # radians per unit of rotation action
OPEN, CLOSE = -1.0, 1.0
EMPTY_HAND = 0.01  # m between the Panda's fingers below which a closed hand holds nothing
FINGERS_STILL = 2e-4  # m of finger travel in one step below which closing fingers have stopped

Phase = Callable[[], np.ndarray]  # one step of a phase: the action


# --------------------------------------------------------------------------- geometry


def down_rotation(yaw: float) -> np.ndarray:
    """The gripper pointing straight down, its fingers closing along ``(cos yaw, sin yaw, 0)``.

    The columns are the grip site's axes in the world: x closes the fingers, z is the approach.
    """
    x = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    z = np.array([0.0, 0.0, -1.0])
    return np.column_stack([x, np.cross(z, x), z])


def yaw_of(rot: np.ndarray) -> float:
    """The heading of a frame's x axis projected on the table plane."""
    return math.atan2(rot[1, 0], rot[0, 0])


def nearest_equivalent(angle: float, reference: float, period: float) -> float:
    """``angle + k·period`` closest to ``reference`` (a symmetric grasp has several equal yaws)."""
    return angle + period * round((reference - angle) / period)


def above(pos: np.ndarray, dz: float) -> np.ndarray:
    """``pos`` raised by ``dz`` metres."""
    return np.asarray(pos, dtype=float) + np.array([0.0, 0.0, dz])


def _limit(vector: np.ndarray, norm: float) -> np.ndarray:
    """``vector`` shortened to at most ``norm``."""
    length = float(np.linalg.norm(vector))
    return vector * (norm / length) if length > norm else vector


# --------------------------------------------------------------------------- base machine


class PhaseExpert:
    """A named-phase state machine that servoes the grip site towards target poses.

    The shared phases pick the object up from above: ``approach`` (hover over the grasp point,
    fingers open, yaw set), ``descend`` (slowly, to the grasp point) and ``grasp`` (close and
    wait). An empty grasp, or an object that slips out later, sends the machine back to
    ``approach`` with a fresh plan. Subclasses say where to grasp (``_plan``, ``_grasp_point``)
    and add their own phases after ``grasp`` in :meth:`_phases`: one method each, which returns
    the action and moves on with :meth:`_goto`. Once the task succeeds the phase is ``done``: hold.
    """

    hover_m = 0.08  # above the grasp point before descending
    approach_tolerance_m = 0.01  # hovering this close (and this square) ends the approach
    approach_tolerance_rad = 0.05
    approach_max_steps = 80
    descend_speed_m = 0.02  # per step
    descend_tolerance_m = 0.005
    descend_max_steps = 50
    grasp_steps = 15  # at most this many steps for the fingers to close
    release_steps = 10  # steps the fingers get to open before retreating
    after_grasp = "lift"  # the phase that follows a good grasp
    done_gripper = CLOSE  # the gripper command while holding still after success
    carrying: frozenset[str] = frozenset({"lift"})  # phases in which the object must be in the hand

    def __init__(self, env: ViewpointEnv) -> None:
        self.env = env
        self.phase = "approach"
        self.phase_steps = 0
        self.last_width = 0.0
        self.rot = down_rotation(math.pi / 2)  # the Panda's home: fingers close along world y
        self.steps = self._phases()

    # -- interface
    def reset(self) -> None:
        """Read the new scene and start from ``approach``."""
        self._goto("approach")
        self._plan()

    def act(self, obs: dict[str, Any]) -> np.ndarray:
        """The next action (reads privileged simulator state; ``obs`` is not needed)."""
        if self.phase != "done" and self.env.is_success():
            self._goto("done")
        elif self.phase in self.carrying and not self._holding():
            self._regrasp()
        action = np.clip(self.steps[self.phase](), -1.0, 1.0)
        self.phase_steps += 1
        return action

    # -- what subclasses provide
    def _phases(self) -> dict[str, Phase]:
        """Each phase's step by name; a subclass adds its phases after ``grasp`` to these."""
        return {
            "approach": self._approach,
            "descend": self._descend,
            "grasp": self._grasp,
            "release": self._release,
            "done": self._done,
        }

    def _plan(self) -> None:
        """Read the scene: the grasp yaw (``self.rot``), goals."""
        raise NotImplementedError

    def _grasp_point(self) -> np.ndarray:
        """Where the grip site closes on the object (world frame)."""
        raise NotImplementedError

    # -- shared phases
    def _approach(self) -> np.ndarray:
        action, dist, angle = self._servo(above(self._grasp_point(), self.hover_m), self.rot, OPEN)
        close = dist < self.approach_tolerance_m and angle < self.approach_tolerance_rad
        if close or self.phase_steps > self.approach_max_steps:
            self._goto("descend")
        return action

    def _descend(self) -> np.ndarray:
        action, dist, _ = self._servo(self._grasp_point(), self.rot, OPEN, speed=self.descend_speed_m)
        if dist < self.descend_tolerance_m or self.phase_steps > self.descend_max_steps:
            self._goto("grasp")
        return action

    def _grasp(self) -> np.ndarray:
        # Move on as soon as the fingers have stopped on the object, not after a fixed wait: a
        # policy can see the closed fingers but not a timer, so a fixed wait is unlearnable.
        width = self.env.finger_opening()
        stalled = self.phase_steps > 0 and abs(width - self.last_width) < FINGERS_STILL
        self.last_width = width
        if (stalled and width > EMPTY_HAND) or self.phase_steps >= self.grasp_steps:
            if self._holding():
                self.grasped_at = self.env.grip_site_pose()[0]
                self._goto(self.after_grasp)
            else:
                self._regrasp()
        return self._hold(CLOSE)

    def _release(self) -> np.ndarray:
        """Open the fingers in place for ``release_steps``, then ``retreat`` (place-and-leave tasks)."""
        if self.phase_steps >= self.release_steps:
            self._goto("retreat")
        return self._hold(OPEN)

    def _done(self) -> np.ndarray:
        return self._hold(self.done_gripper)

    # -- helpers
    def _goto(self, phase: str) -> None:
        if phase not in self.steps:
            raise VantageError(f"{type(self).__name__} has no phase {phase!r}: add it to _phases")
        self.phase = phase
        self.phase_steps = 0

    def _regrasp(self) -> None:
        self._plan()
        self._goto("approach")

    def _hand_speed(self) -> float:
        return float(np.linalg.norm(self.env.grip_site_velocity()))

    def _holding(self) -> bool:
        """Whether the closed fingers stopped on something (an empty hand closes to ~1 mm)."""
        return self.env.finger_opening() > EMPTY_HAND

    def _servo(
        self,
        target_pos: np.ndarray,
        target_rot: np.ndarray,
        gripper: float,
        *,
        speed: float = 0.03,
        rot_speed: float = 0.25,
        z_speed: float | None = None,
        gain: float = 1.0,
        damping: float = 0.0,
        rot_gain: float = 1.0,
    ) -> tuple[np.ndarray, float, float]:
        """The action towards a grip-site pose, at most ``speed`` m and ``rot_speed`` rad per step.

        The commanded step is ``gain`` × the position error minus ``damping`` × the hand's velocity
        (brakes before the target instead of overshooting it), and ``rot_gain`` × the orientation
        error. With ``z_speed`` the vertical motion has its own limit, so that a slow descent does
        not slow down the horizontal alignment. Returns the action and the remaining position (m)
        and orientation (rad) errors.
        """
        pos, rot = self.env.grip_site_pose()
        delta = np.asarray(target_pos, dtype=float) - pos
        dist = float(np.linalg.norm(delta))
        delta = gain * delta - damping * self.env.grip_site_velocity()
        if z_speed is None:
            delta = _limit(delta, speed)
        else:
            delta = np.array([*_limit(delta[:2], speed), *_limit(delta[2:], z_speed)])
        turn = Rotation.from_matrix(target_rot @ rot.T).as_rotvec()
        angle = float(np.linalg.norm(turn))
        turn = _limit(rot_gain * turn, rot_speed)
        return np.concatenate([delta / POS_SCALE, turn / ROT_SCALE, [gripper]]), dist, angle

    @staticmethod
    def _hold(gripper: float) -> np.ndarray:
        """Stay where you are; only the gripper acts."""
        return np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, gripper])


# --------------------------------------------------------------------------- Lift


class LiftExpert(PhaseExpert):
    """Lift the cube: fingers square to its faces, grasp at its centre, lift straight up."""

    cube = "cube_main"  # the cube's body
    grasp_steps = 8
    grasp_below_centre_m = 0.003
    lift_height_m = 0.12
    lift_speed_m = 0.02

    def _phases(self) -> dict[str, Phase]:
        return {**super()._phases(), "lift": self._lift}

    def _plan(self) -> None:
        cube_yaw = yaw_of(self.env.body_pose(self.cube)[1])
        self.rot = down_rotation(nearest_equivalent(cube_yaw, math.pi / 2, math.pi / 2))

    def _grasp_point(self) -> np.ndarray:
        return above(self.env.body_pose(self.cube)[0], -self.grasp_below_centre_m)

    def _lift(self) -> np.ndarray:
        action, _, _ = self._servo(above(self.grasped_at, self.lift_height_m), self.rot, CLOSE, speed=self.lift_speed_m)
        return action


class _PlacingExpert(PhaseExpert):
    """The placing tasks' phases after the grasp: lift, carry, lower, let go (open) and retreat."""

    done_gripper = OPEN
    carrying = frozenset({"lift", "carry", "lower"})

    def _phases(self) -> dict[str, Phase]:
        return {**super()._phases(), "lift": self._lift, "carry": self._carry, "lower": self._lower,
                "retreat": self._retreat}  # fmt: skip

    def _lift(self) -> np.ndarray:
        raise NotImplementedError

    def _carry(self) -> np.ndarray:
        raise NotImplementedError

    def _lower(self) -> np.ndarray:
        raise NotImplementedError

    def _retreat(self) -> np.ndarray:
        raise NotImplementedError


# --------------------------------------------------------------------------- PickPlaceCan


class PickPlaceCanExpert(_PlacingExpert):
    """Pick the can from the left bin, carry it above the bin walls, lower it into its compartment."""

    can = "Can_main"  # the can's body
    hover_m = 0.10  # the open fingers stay above the bin walls
    grasp_above_centre_m = 0.01
    carry_z_m = 1.05  # grip-site height for the transfer, clear of the bin walls
    release_z_m = 0.93  # grip-site height above the target where the can is let go
    # robosuite's target is the compartment's centre, at the edge of the Panda's reach: aim at a
    # point nearer the robot that still leaves the can's radius and a margin to the walls
    reach_margin_m = np.array([0.04, 0.05, 0.0])
    lift_speed_m, lift_tolerance_m, lift_max_steps = 0.025, 0.02, 60
    carry_speed_m, carry_tolerance_m, carry_max_steps = 0.03, 0.015, 120
    lower_speed_m, lower_tolerance_m, lower_max_steps = 0.02, 0.01, 60
    retreat_speed_m = 0.02
    grasp_steps = 8

    def _plan(self) -> None:
        self.target = self.env.placement_goal("can") - self.reach_margin_m
        self.rot = down_rotation(math.pi / 2)  # a cylinder: any yaw grips; keep the home one

    def _grasp_point(self) -> np.ndarray:
        return above(self.env.body_pose(self.can)[0], self.grasp_above_centre_m)

    def _lift(self) -> np.ndarray:
        target = np.array([*self.grasped_at[:2], self.carry_z_m])
        action, dist, _ = self._servo(target, self.rot, CLOSE, speed=self.lift_speed_m)
        if dist < self.lift_tolerance_m or self.phase_steps > self.lift_max_steps:
            self._goto("carry")
        return action

    def _carry(self) -> np.ndarray:
        action, dist, _ = self._servo([*self.target[:2], self.carry_z_m], self.rot, CLOSE, speed=self.carry_speed_m)
        if dist < self.carry_tolerance_m or self.phase_steps > self.carry_max_steps:
            self._goto("lower")
        return action

    def _lower(self) -> np.ndarray:
        action, dist, _ = self._servo([*self.target[:2], self.release_z_m], self.rot, CLOSE, speed=self.lower_speed_m)
        if dist < self.lower_tolerance_m or self.phase_steps > self.lower_max_steps:
            self._goto("release")
        return action

    def _retreat(self) -> np.ndarray:
        action, _, _ = self._servo([*self.target[:2], self.carry_z_m], self.rot, OPEN, speed=self.retreat_speed_m)
        return action


# --------------------------------------------------------------------------- NutAssemblySquare


class NutAssemblySquareExpert(_PlacingExpert):
    """Put the square nut on the square peg.

    Grasps the handle with the fingers across it, then servoes the *nut*, not the gripper: its
    centre over the peg, its plane level (correcting any tilt the grasp lets in) and its yaw
    turned to one of the peg's square symmetries; lowers it slowly around the peg and lets go
    once the peg is well inside the hole.
    """

    nut, handle, peg_body = "SquareNut_main", "SquareNut_handle_site", "peg1"  # body, site, body
    descend_speed_m = 0.015
    carry_nut_z_m = 1.0  # nut-centre height for the transfer (the peg's top is at 0.95)
    release_nut_z_m = 0.90  # nut-centre height where the nut is let go around the peg
    centred_m = 0.003  # nut centre this close to the peg's axis counts as over it (the hole leaves ~6 mm)
    settled_speed_m_s = 0.02  # hand speed below which the nut hangs still over the peg
    lift_speed_m, lift_tolerance_m, lift_max_steps = 0.02, 0.02, 60
    carry_speed_m, carry_max_steps = 0.025, 120
    lower_speed_m, lower_z_speed_m, lower_max_steps = 0.02, 0.01, 80
    retreat_rise_m, retreat_speed_m = 0.05, 0.02
    # nut yaws at the peg (handle to +y, to the robot, to -y): with the handle pointing away from
    # the robot (+x) the gripper would be beyond the arm's reach
    goal_yaws = (math.pi / 2, math.pi, -math.pi / 2)
    # stiffer, damped servo for the final alignment over the peg: the arm's joint friction stalls
    # the plain one a few millimetres short, and the hole leaves only ~6 mm each side
    align: ClassVar[dict[str, float]] = {"gain": 3.0, "damping": 0.1, "rot_gain": 2.0}

    def _plan(self) -> None:
        self.peg = self.env.body_pose(self.peg_body)[0]
        nut_yaw = yaw_of(self.env.body_pose(self.nut)[1])
        # the handle runs along the nut's x axis: close the fingers across it, along the nut's y
        self.rot = down_rotation(nearest_equivalent(nut_yaw + math.pi / 2, math.pi / 2, math.pi))
        goals = [nearest_equivalent(g, nut_yaw, 2 * math.pi) for g in self.goal_yaws]
        self.nut_goal = Rotation.from_euler("z", min(goals, key=lambda g: abs(g - nut_yaw))).as_matrix()

    def _grasp_point(self) -> np.ndarray:
        return self.env.site_position(self.handle)

    def _nut_servo(self, nut_target: np.ndarray, speed: float, z_speed: float | None = None, **servo: float
                   ) -> tuple[np.ndarray, float]:  # fmt: skip
        """The action taking the held nut's centre to ``nut_target``, level and at its goal yaw."""
        pos, rot = self.env.grip_site_pose()
        nut_pos, nut_rot = self.env.body_pose(self.nut)
        hand_goal = self.nut_goal @ nut_rot.T @ rot  # turns the nut, and the hand with it
        target = pos + (nut_target - nut_pos)
        action, dist, _ = self._servo(target, hand_goal, CLOSE, speed=speed, z_speed=z_speed, **servo)
        return action, dist

    def _off_peg(self) -> float:
        """Horizontal distance (m) from the nut's centre to the peg's axis."""
        return float(np.linalg.norm(self.env.body_pose(self.nut)[0][:2] - self.peg[:2]))

    def _lift(self) -> np.ndarray:
        nut_pos = self.env.body_pose(self.nut)[0]
        action, dist = self._nut_servo(np.array([nut_pos[0], nut_pos[1], self.carry_nut_z_m]), self.lift_speed_m)
        if dist < self.lift_tolerance_m or self.phase_steps > self.lift_max_steps:
            self._goto("carry")
        return action

    def _carry(self) -> np.ndarray:
        target = np.array([*self.peg[:2], self.carry_nut_z_m])
        action, _ = self._nut_servo(target, self.carry_speed_m, damping=0.1)
        settled = self._off_peg() < self.centred_m and self._hand_speed() < self.settled_speed_m_s
        if settled or self.phase_steps > self.carry_max_steps:
            self._goto("lower")
        return action

    def _lower(self) -> np.ndarray:
        # descend only while the nut is centred on the peg (the hole leaves ~6 mm each side)
        nut_pos = self.env.body_pose(self.nut)[0]
        centred = self._off_peg() < self.centred_m
        z = self.release_nut_z_m - 0.01 if centred else min(nut_pos[2], self.carry_nut_z_m)
        target = np.array([*self.peg[:2], z])
        action, _ = self._nut_servo(target, self.lower_speed_m, z_speed=self.lower_z_speed_m, **self.align)
        if nut_pos[2] < self.release_nut_z_m or self.phase_steps > self.lower_max_steps:
            self._goto("release")
        return action

    def _retreat(self) -> np.ndarray:
        pos, rot = self.env.grip_site_pose()
        action, _, _ = self._servo(above(pos, self.retreat_rise_m), rot, OPEN, speed=self.retreat_speed_m)
        return action


# --------------------------------------------------------------------------- registry


def make_expert(task_name: str, env: ViewpointEnv) -> PhaseExpert:
    """The scripted expert the task names (:attr:`~vantage.sim.tasks.TaskSpec.expert`), acting in ``env``."""
    task = get_task(task_name)
    if task.expert is None:
        with_expert = ", ".join(name for name, spec in TASKS.items() if spec.expert)
        raise VantageError(f"no scripted expert for task {task_name!r}: choose one of {with_expert}")
    module, _, name = task.expert.partition(":")
    expert = vars(importlib.import_module(module)).get(name)
    if not (isinstance(expert, type) and issubclass(expert, PhaseExpert)):
        raise VantageError(f"task {task_name}: its expert {task.expert} is not a PhaseExpert subclass")
    return expert(env)
