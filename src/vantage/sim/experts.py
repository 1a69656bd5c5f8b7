"""Scripted experts: demonstrators that read privileged simulator state (object poses) and act.

One class per task behind one small interface (:class:`ScriptedExpert`): ``reset`` reads the new
scene, ``act`` returns the next 7-number action for the BASIC composite controller
(OSC_POSE arm, deltas in the robot base frame, which is aligned with the world frame):
``[dx, dy, dz]`` × 0.05 m, an axis-angle rotation × 0.5 rad, and the gripper (+1 closes).

Each expert is a small state machine whose phases have readable names (``approach``,
``descend``, ``grasp``, ``lift``, …). Every phase servoes the gripper towards a target pose with a
speed limit, so trajectories are short, smooth and deterministic: the same scene gives the same
actions. Once the task succeeds the expert holds still.

Episodes are recorded by :func:`vantage.data.demos.record_episode` (robomimic's convention: the
simulator state *before* each action, so T states for T actions).
"""

from __future__ import annotations

import math
from typing import Any, ClassVar, Protocol

import numpy as np
from scipy.spatial.transform import Rotation

from vantage.errors import VantageError
from vantage.sim.env import ViewpointEnv

POS_SCALE = 0.05  # metres per unit of position action
ROT_SCALE = 0.5  # radians per unit of rotation action
OPEN, CLOSE = -1.0, 1.0
EMPTY_HAND = 0.01  # m between the Panda's fingers below which a closed hand holds nothing
FINGERS_STILL = 2e-4  # m of finger travel in one step below which closing fingers have stopped


class ScriptedExpert(Protocol):
    """A demonstrator: plans from the scene at ``reset`` and returns one action per ``act``."""

    def reset(self, env: ViewpointEnv) -> None: ...

    def act(self, env: ViewpointEnv, obs: dict[str, Any]) -> np.ndarray: ...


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


def body_rotation(sim: Any, body_id: int) -> np.ndarray:
    return np.array(sim.data.body_xmat[body_id]).reshape(3, 3)


# --------------------------------------------------------------------------- base machine


class _PhaseExpert:
    """A named-phase state machine that servoes the grip site towards target poses.

    The shared phases pick the object up from above: ``approach`` (hover over the grasp point,
    fingers open, yaw set), ``descend`` (slowly, to the grasp point) and ``grasp`` (close and
    wait). An empty grasp, or an object that slips out later, sends the machine back to
    ``approach`` with a fresh plan. Subclasses say where to grasp (``_plan``, ``_grasp_point``)
    and add their own phases after ``grasp``: one ``_<phase>`` method each, which returns the
    action and moves on with :meth:`_goto`. Once the task succeeds the phase is ``done``: hold.
    """

    hover = 0.08  # m above the grasp point before descending
    descend_speed = 0.02  # m per step
    grasp_steps = 15  # at most this many steps for the fingers to close
    release_steps = 10  # steps the fingers get to open before retreating
    after_grasp = "lift"  # the phase that follows a good grasp
    done_gripper = CLOSE  # the gripper command while holding still after success
    carrying: frozenset[str] = frozenset({"lift"})  # phases in which the object must be in the hand

    def __init__(self) -> None:
        self.phase = "approach"
        self.phase_steps = 0
        self.last_width = 0.0
        self.rot = down_rotation(math.pi / 2)  # the Panda's home: fingers close along world y

    # -- interface
    def reset(self, env: ViewpointEnv) -> None:
        """Read the new scene and start from ``approach``."""
        self._goto("approach")
        self._plan(env)

    def act(self, env: ViewpointEnv, obs: dict[str, Any]) -> np.ndarray:
        """The next action (reads privileged simulator state; ``obs`` is not needed)."""
        if self.phase != "done" and env.is_success():
            self._goto("done")
        elif self.phase in self.carrying and not self._holding(env):
            self._regrasp(env)
        action = np.clip(getattr(self, "_" + self.phase)(env), -1.0, 1.0)
        self.phase_steps += 1
        return action

    # -- what subclasses provide
    def _plan(self, env: ViewpointEnv) -> None:
        """Read the scene: object ids, the grasp yaw (``self.rot``), goals."""
        raise NotImplementedError

    def _grasp_point(self, env: ViewpointEnv) -> np.ndarray:
        """Where the grip site closes on the object (world frame)."""
        raise NotImplementedError

    # -- shared phases
    def _approach(self, env: ViewpointEnv) -> np.ndarray:
        action, dist, angle = self._servo(env, above(self._grasp_point(env), self.hover), self.rot, OPEN)
        if (dist < 0.01 and angle < 0.05) or self.phase_steps > 80:
            self._goto("descend")
        return action

    def _descend(self, env: ViewpointEnv) -> np.ndarray:
        action, dist, _ = self._servo(env, self._grasp_point(env), self.rot, OPEN, speed=self.descend_speed)
        if dist < 0.005 or self.phase_steps > 50:
            self._goto("grasp")
        return action

    def _grasp(self, env: ViewpointEnv) -> np.ndarray:
        # Move on as soon as the fingers have stopped on the object, not after a fixed wait: a
        # policy can see the closed fingers but not a timer, so a fixed wait is unlearnable.
        width = self._finger_width(env)
        stalled = self.phase_steps > 0 and abs(width - self.last_width) < FINGERS_STILL
        self.last_width = width
        if (stalled and width > EMPTY_HAND) or self.phase_steps >= self.grasp_steps:
            if self._holding(env):
                self.grasped_at = self._grip_site(env)[0]
                self._goto(self.after_grasp)
            else:
                self._regrasp(env)
        return self._hold(CLOSE)

    def _release(self, env: ViewpointEnv) -> np.ndarray:
        """Open the fingers in place for ``release_steps``, then ``retreat`` (place-and-leave tasks)."""
        if self.phase_steps >= self.release_steps:
            self._goto("retreat")
        return self._hold(OPEN)

    def _done(self, env: ViewpointEnv) -> np.ndarray:
        return self._hold(self.done_gripper)

    # -- helpers
    def _goto(self, phase: str) -> None:
        self.phase = phase
        self.phase_steps = 0

    def _regrasp(self, env: ViewpointEnv) -> None:
        self._plan(env)
        self._goto("approach")

    def _grip_site(self, env: ViewpointEnv) -> tuple[np.ndarray, np.ndarray]:
        sid = env.env.robots[0].eef_site_id["right"]
        return np.array(env.sim.data.site_xpos[sid]), np.array(env.sim.data.site_xmat[sid]).reshape(3, 3)

    def _hand_velocity(self, env: ViewpointEnv) -> np.ndarray:
        """The grip site's linear velocity (m/s)."""
        sid = env.env.robots[0].eef_site_id["right"]
        return np.array(env.sim.data.get_site_xvelp(env.sim.model.site_id2name(sid)))

    def _hand_speed(self, env: ViewpointEnv) -> float:
        return float(np.linalg.norm(self._hand_velocity(env)))

    def _finger_width(self, env: ViewpointEnv) -> float:
        robot = env.env.robots[0]
        fingers = env.sim.data.qpos[robot._ref_gripper_joint_pos_indexes["right"]]
        return float(fingers[0] - fingers[1])

    def _holding(self, env: ViewpointEnv) -> bool:
        """Whether the closed fingers stopped on something (an empty hand closes to ~1 mm)."""
        return self._finger_width(env) > EMPTY_HAND

    def _servo(
        self,
        env: ViewpointEnv,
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
        pos, rot = self._grip_site(env)
        delta = np.asarray(target_pos, dtype=float) - pos
        dist = float(np.linalg.norm(delta))
        delta = gain * delta - damping * self._hand_velocity(env)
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


class LiftExpert(_PhaseExpert):
    """Lift the cube: fingers square to its faces, grasp at its centre, lift straight up."""

    grasp_steps = 8
    lift_height = 0.12

    def _plan(self, env: ViewpointEnv) -> None:
        self.cube_id = env.env.cube_body_id
        cube_yaw = yaw_of(body_rotation(env.sim, self.cube_id))
        self.rot = down_rotation(nearest_equivalent(cube_yaw, math.pi / 2, math.pi / 2))

    def _grasp_point(self, env: ViewpointEnv) -> np.ndarray:
        return above(env.sim.data.body_xpos[self.cube_id], -0.003)

    def _lift(self, env: ViewpointEnv) -> np.ndarray:
        action, _, _ = self._servo(env, above(self.grasped_at, self.lift_height), self.rot, CLOSE, speed=0.02)
        return action


# --------------------------------------------------------------------------- PickPlaceCan


class PickPlaceCanExpert(_PhaseExpert):
    """Pick the can from the left bin, carry it above the bin walls, lower it into its compartment."""

    hover = 0.10  # the open fingers stay above the bin walls
    carry_z = 1.05  # grip-site height for the transfer, clear of the bin walls
    release_z = 0.93  # grip-site height above the target where the can is let go
    # robosuite's target is the compartment's centre, at the edge of the Panda's reach: aim at a
    # point nearer the robot that still leaves the can's radius and a margin to the walls
    reach_margin = np.array([0.04, 0.05, 0.0])
    grasp_steps = 8
    done_gripper = OPEN
    carrying = frozenset({"lift", "carry", "lower"})

    def _plan(self, env: ViewpointEnv) -> None:
        e = env.env
        self.can_id = e.obj_body_id["Can"]
        self.target = np.array(e.target_bin_placements[e.object_to_id["can"]], dtype=float) - self.reach_margin
        self.rot = down_rotation(math.pi / 2)  # a cylinder: any yaw grips; keep the home one

    def _grasp_point(self, env: ViewpointEnv) -> np.ndarray:
        return above(env.sim.data.body_xpos[self.can_id], 0.01)

    def _lift(self, env: ViewpointEnv) -> np.ndarray:
        target = np.array([*self.grasped_at[:2], self.carry_z])
        action, dist, _ = self._servo(env, target, self.rot, CLOSE, speed=0.025)
        if dist < 0.02 or self.phase_steps > 60:
            self._goto("carry")
        return action

    def _carry(self, env: ViewpointEnv) -> np.ndarray:
        action, dist, _ = self._servo(env, [*self.target[:2], self.carry_z], self.rot, CLOSE, speed=0.03)
        if dist < 0.015 or self.phase_steps > 120:
            self._goto("lower")
        return action

    def _lower(self, env: ViewpointEnv) -> np.ndarray:
        action, dist, _ = self._servo(env, [*self.target[:2], self.release_z], self.rot, CLOSE, speed=0.02)
        if dist < 0.01 or self.phase_steps > 60:
            self._goto("release")
        return action

    def _retreat(self, env: ViewpointEnv) -> np.ndarray:
        action, _, _ = self._servo(env, [*self.target[:2], self.carry_z], self.rot, OPEN, speed=0.02)
        return action


# --------------------------------------------------------------------------- NutAssemblySquare


class NutAssemblySquareExpert(_PhaseExpert):
    """Put the square nut on the square peg.

    Grasps the handle with the fingers across it, then servoes the *nut*, not the gripper: its
    centre over the peg, its plane level (correcting any tilt the grasp lets in) and its yaw
    turned to one of the peg's square symmetries; lowers it slowly around the peg and lets go
    once the peg is well inside the hole.
    """

    descend_speed = 0.015
    carry_nut_z = 1.0  # nut-centre height for the transfer (the peg's top is at 0.95)
    release_nut_z = 0.90  # nut-centre height where the nut is let go around the peg
    # nut yaws at the peg (handle to +y, to the robot, to -y): with the handle pointing away from
    # the robot (+x) the gripper would be beyond the arm's reach
    goal_yaws = (math.pi / 2, math.pi, -math.pi / 2)
    # stiffer, damped servo for the final alignment over the peg: the arm's joint friction stalls
    # the plain one a few millimetres short, and the hole leaves only ~6 mm each side
    align: ClassVar[dict[str, float]] = {"gain": 3.0, "damping": 0.1, "rot_gain": 2.0}
    done_gripper = OPEN
    carrying = frozenset({"lift", "carry", "lower"})

    def _plan(self, env: ViewpointEnv) -> None:
        e = env.env
        nut = e.nuts[0]
        self.nut_id = e.obj_body_id[nut.name]
        self.handle_id = e.sim.model.site_name2id(nut.important_sites["handle"])
        self.peg = np.array(e.sim.data.body_xpos[e.peg1_body_id], dtype=float)
        nut_yaw = yaw_of(body_rotation(e.sim, self.nut_id))
        # the handle runs along the nut's x axis: close the fingers across it, along the nut's y
        self.rot = down_rotation(nearest_equivalent(nut_yaw + math.pi / 2, math.pi / 2, math.pi))
        goals = [nearest_equivalent(g, nut_yaw, 2 * math.pi) for g in self.goal_yaws]
        self.nut_goal = Rotation.from_euler("z", min(goals, key=lambda g: abs(g - nut_yaw))).as_matrix()

    def _grasp_point(self, env: ViewpointEnv) -> np.ndarray:
        return np.array(env.sim.data.site_xpos[self.handle_id])

    def _nut_servo(
        self, env: ViewpointEnv, nut_target: np.ndarray, speed: float, z_speed: float | None = None, **servo: float
    ) -> tuple[np.ndarray, float]:
        """The action taking the held nut's centre to ``nut_target``, level and at its goal yaw."""
        pos, rot = self._grip_site(env)
        nut_pos = np.array(env.sim.data.body_xpos[self.nut_id])
        hand_goal = self.nut_goal @ body_rotation(env.sim, self.nut_id).T @ rot  # turns the nut, and the hand with it
        target = pos + (nut_target - nut_pos)
        action, dist, _ = self._servo(env, target, hand_goal, CLOSE, speed=speed, z_speed=z_speed, **servo)
        return action, dist

    def _off_peg(self, env: ViewpointEnv) -> float:
        """Horizontal distance (m) from the nut's centre to the peg's axis."""
        return float(np.linalg.norm(env.sim.data.body_xpos[self.nut_id][:2] - self.peg[:2]))

    def _lift(self, env: ViewpointEnv) -> np.ndarray:
        nut_pos = env.sim.data.body_xpos[self.nut_id]
        action, dist = self._nut_servo(env, np.array([nut_pos[0], nut_pos[1], self.carry_nut_z]), 0.02)
        if dist < 0.02 or self.phase_steps > 60:
            self._goto("carry")
        return action

    def _carry(self, env: ViewpointEnv) -> np.ndarray:
        action, _ = self._nut_servo(env, np.array([*self.peg[:2], self.carry_nut_z]), 0.025, damping=0.1)
        if (self._off_peg(env) < 0.003 and self._hand_speed(env) < 0.02) or self.phase_steps > 120:
            self._goto("lower")
        return action

    def _lower(self, env: ViewpointEnv) -> np.ndarray:
        # descend only while the nut is centred on the peg (the hole leaves ~6 mm each side)
        nut_pos = env.sim.data.body_xpos[self.nut_id]
        centred = self._off_peg(env) < 0.003
        z = self.release_nut_z - 0.01 if centred else min(nut_pos[2], self.carry_nut_z)
        action, _ = self._nut_servo(env, np.array([*self.peg[:2], z]), 0.02, z_speed=0.01, **self.align)
        if nut_pos[2] < self.release_nut_z or self.phase_steps > 80:
            self._goto("release")
        return action

    def _retreat(self, env: ViewpointEnv) -> np.ndarray:
        pos, rot = self._grip_site(env)
        action, _, _ = self._servo(env, above(pos, 0.05), rot, OPEN, speed=0.02)
        return action


# --------------------------------------------------------------------------- registry and recording

EXPERTS: dict[str, type[_PhaseExpert]] = {
    "Lift": LiftExpert,
    "PickPlaceCan": PickPlaceCanExpert,
    "NutAssemblySquare": NutAssemblySquareExpert,
}


def make_expert(task_name: str) -> ScriptedExpert:
    """The scripted expert of a task (exact robosuite spelling)."""
    try:
        return EXPERTS[task_name]()
    except KeyError:
        raise VantageError(f"no scripted expert for task {task_name!r}: choose one of {', '.join(EXPERTS)}") from None
