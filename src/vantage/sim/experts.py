"""Scripted experts: demonstrators that read privileged simulator state (object poses) and act.

One class per task behind one small interface (:class:`ScriptedExpert`): ``reset`` reads the new
scene, ``act`` returns the next 7-number action for the BASIC composite controller
(OSC_POSE arm, deltas in the robot base frame, which is aligned with the world frame):
``[dx, dy, dz]`` × 0.05 m, an axis-angle rotation × 0.5 rad, and the gripper (+1 closes).

Each expert is a small state machine whose phases have readable names (``approach``,
``descend``, ``grasp``, ``lift``, …). Every phase servoes the gripper towards a target pose with a
speed limit, so trajectories are short, smooth and deterministic: the same scene gives the same
actions. Once the task succeeds the expert holds still.

:func:`run_expert_episode` records one episode in robomimic's convention (the simulator state
*before* each action, so T states for T actions) as an :class:`EpisodeRecord`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from scipy.spatial.transform import Rotation

from vantage.errors import VantageError
from vantage.sim.env import ViewpointEnv

POS_SCALE = 0.05  # metres per unit of position action
ROT_SCALE = 0.5  # radians per unit of rotation action
OPEN, CLOSE = -1.0, 1.0
LOW_DIM_KEYS = ("robot0_eef_pos", "robot0_eef_quat", "robot0_gripper_qpos")
OBJECT_KEY = "object"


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


def body_rotation(sim: Any, body_id: int) -> np.ndarray:
    return np.array(sim.data.body_xmat[body_id]).reshape(3, 3)


# --------------------------------------------------------------------------- base machine


class _PhaseExpert:
    """A named-phase state machine that servoes the grip site towards target poses.

    Subclasses implement ``_plan`` (read the scene) and one ``_<phase>`` method per phase; each
    returns the action and sets the next phase with :meth:`_goto`.
    """

    first_phase = "approach"

    def __init__(self) -> None:
        self.phase = self.first_phase
        self.phase_steps = 0
        self.yaw = math.pi / 2  # the Panda's home yaw: fingers close along world y

    # -- interface
    def reset(self, env: ViewpointEnv) -> None:
        self.phase = self.first_phase
        self.phase_steps = 0
        self._plan(env)

    def act(self, env: ViewpointEnv, obs: dict[str, Any]) -> np.ndarray:
        if self.phase != "done" and env.is_success():
            self._goto("done")
        handler = getattr(self, "_" + self.phase)
        action = np.clip(handler(env), -1.0, 1.0)
        self.phase_steps += 1
        return action

    # -- helpers
    def _plan(self, env: ViewpointEnv) -> None:
        raise NotImplementedError

    def _goto(self, phase: str) -> None:
        self.phase = phase
        self.phase_steps = 0

    def _grip_site(self, env: ViewpointEnv) -> tuple[np.ndarray, np.ndarray]:
        robot = env.env.robots[0]
        sid = robot.eef_site_id["right"]
        pos = np.array(env.sim.data.site_xpos[sid])
        rot = np.array(env.sim.data.site_xmat[sid]).reshape(3, 3)
        return pos, rot

    def _servo(
        self,
        env: ViewpointEnv,
        target_pos: np.ndarray,
        target_rot: np.ndarray,
        gripper: float,
        *,
        speed: float = 0.03,
        rot_speed: float = 0.25,
    ) -> tuple[np.ndarray, float]:
        """The action moving the grip site towards a pose, at most ``speed`` m and ``rot_speed`` rad per step.

        Returns the action and the remaining position error (m).
        """
        pos, rot = self._grip_site(env)
        delta = np.asarray(target_pos, dtype=float) - pos
        dist = float(np.linalg.norm(delta))
        if dist > speed:
            delta *= speed / dist
        turn = Rotation.from_matrix(target_rot @ rot.T).as_rotvec()
        angle = float(np.linalg.norm(turn))
        if angle > rot_speed:
            turn *= rot_speed / angle
        action = np.concatenate([delta / POS_SCALE, turn / ROT_SCALE, [gripper]])
        return action, dist

    def _hold(self, env: ViewpointEnv, gripper: float) -> np.ndarray:
        action = np.zeros(7)
        action[6] = gripper
        return action

    def _done(self, env: ViewpointEnv) -> np.ndarray:
        return self._hold(env, self.done_gripper)

    done_gripper = CLOSE


# --------------------------------------------------------------------------- Lift


class LiftExpert(_PhaseExpert):
    """Lift the cube: approach from above with the fingers square to its faces, grasp, lift."""

    hover = 0.08  # m above the cube before descending
    lift_height = 0.12

    def _plan(self, env: ViewpointEnv) -> None:
        e = env.env
        self.cube_id = e.cube_body_id
        cube_yaw = yaw_of(body_rotation(e.sim, self.cube_id))
        self.yaw = nearest_equivalent(cube_yaw, math.pi / 2, math.pi / 2)
        self.rot = down_rotation(self.yaw)
        self.done_gripper = CLOSE

    def _cube(self, env: ViewpointEnv) -> np.ndarray:
        return np.array(env.sim.data.body_xpos[self.cube_id])

    def _approach(self, env: ViewpointEnv) -> np.ndarray:
        action, dist = self._servo(env, above(self._cube(env), self.hover), self.rot, OPEN)
        if dist < 0.01 or self.phase_steps > 60:
            self._goto("descend")
        return action

    def _descend(self, env: ViewpointEnv) -> np.ndarray:
        action, dist = self._servo(env, above(self._cube(env), -0.003), self.rot, OPEN, speed=0.02)
        if dist < 0.006 or self.phase_steps > 40:
            self._goto("grasp")
        return action

    def _grasp(self, env: ViewpointEnv) -> np.ndarray:
        pos, _ = self._grip_site(env)
        action, _ = self._servo(env, pos, self.rot, CLOSE)
        action[:3] = 0.0
        if self.phase_steps >= 8:
            self.lift_from = pos.copy()
            self._goto("lift")
        return action

    def _lift(self, env: ViewpointEnv) -> np.ndarray:
        action, _ = self._servo(env, above(self.lift_from, self.lift_height), self.rot, CLOSE, speed=0.02)
        return action


# --------------------------------------------------------------------------- PickPlaceCan


class PickPlaceCanExpert(_PhaseExpert):
    """Pick the can from the left bin, carry it above the bin walls, lower it into its compartment."""

    hover = 0.10
    carry_z = 1.05  # grip-site height for the transfer, clear of the bin walls
    release_z = 0.93  # grip-site height above the target where the can is let go
    reach_margin = np.array([0.04, 0.05, 0.0])

    def _plan(self, env: ViewpointEnv) -> None:
        e = env.env
        self.can_id = e.obj_body_id["Can"]
        # robosuite's target is the compartment's centre, at the edge of the Panda's reach: aim at a point
        # nearer the robot that still leaves the can's radius and a margin to the compartment walls
        self.target = np.array(e.target_bin_placements[e.object_to_id["can"]], dtype=float) - self.reach_margin
        self.rot = down_rotation(math.pi / 2)
        self.done_gripper = OPEN

    def _can(self, env: ViewpointEnv) -> np.ndarray:
        return np.array(env.sim.data.body_xpos[self.can_id])

    def _approach(self, env: ViewpointEnv) -> np.ndarray:
        target = above(self._can(env), self.hover)
        target[2] = max(target[2], 0.97)
        action, dist = self._servo(env, target, self.rot, OPEN)
        if dist < 0.01 or self.phase_steps > 80:
            self._goto("descend")
        return action

    def _descend(self, env: ViewpointEnv) -> np.ndarray:
        action, dist = self._servo(env, above(self._can(env), 0.01), self.rot, OPEN, speed=0.02)
        if dist < 0.006 or self.phase_steps > 50:
            self._goto("grasp")
        return action

    def _grasp(self, env: ViewpointEnv) -> np.ndarray:
        action = self._hold(env, CLOSE)
        if self.phase_steps >= 8:
            self._goto("lift")
        return action

    def _lift(self, env: ViewpointEnv) -> np.ndarray:
        pos, _ = self._grip_site(env)
        target = np.array([pos[0], pos[1], self.carry_z])
        action, dist = self._servo(env, target, self.rot, CLOSE, speed=0.025)
        if dist < 0.02 or self.phase_steps > 60:
            self._goto("carry")
        return action

    def _carry(self, env: ViewpointEnv) -> np.ndarray:
        target = np.array([self.target[0], self.target[1], self.carry_z])
        action, dist = self._servo(env, target, self.rot, CLOSE, speed=0.03)
        if dist < 0.015 or self.phase_steps > 120:
            self._goto("lower")
        return action

    def _lower(self, env: ViewpointEnv) -> np.ndarray:
        target = np.array([self.target[0], self.target[1], self.release_z])
        action, dist = self._servo(env, target, self.rot, CLOSE, speed=0.02)
        if dist < 0.01 or self.phase_steps > 60:
            self._goto("release")
        return action

    def _release(self, env: ViewpointEnv) -> np.ndarray:
        action = self._hold(env, OPEN)
        if self.phase_steps >= 10:
            self._goto("retreat")
        return action

    def _retreat(self, env: ViewpointEnv) -> np.ndarray:
        target = np.array([self.target[0], self.target[1], self.carry_z])
        action, _ = self._servo(env, target, self.rot, OPEN, speed=0.02)
        return action


# --------------------------------------------------------------------------- NutAssemblySquare


class NutAssemblySquareExpert(_PhaseExpert):
    """Put the square nut on the square peg.

    Grasps the handle with the fingers across it, lifts, then servoes the *nut* (not the
    gripper): its centre over the peg, its yaw to a multiple of 90° (the peg's symmetry) and its
    plane level, correcting any tilt the grasp lets in; then lowers it slowly around the peg and
    lets go once the peg is well inside the hole.
    """

    hover = 0.08
    carry_nut_z = 1.0  # nut-centre height for the transfer (peg top is at 0.95)
    release_nut_z = 0.90  # nut-centre height where the nut is let go around the peg
    goal_yaws = (math.pi / 2, math.pi, -math.pi / 2)  # nut yaws at the peg: handle to +y, -x (robot), -y

    def _plan(self, env: ViewpointEnv) -> None:
        e = env.env
        self.nut = e.nuts[0]
        self.nut_id = e.obj_body_id[self.nut.name]
        self.handle_id = e.sim.model.site_name2id(self.nut.important_sites["handle"])
        self.peg = np.array(e.sim.data.body_xpos[e.peg1_body_id], dtype=float)
        nut_yaw = yaw_of(body_rotation(e.sim, self.nut_id))
        self.yaw = nearest_equivalent(nut_yaw + math.pi / 2, math.pi / 2, math.pi)
        self.rot = down_rotation(self.yaw)
        # the peg is square, so any multiple of 90° fits; the one with the handle pointing away from
        # the robot (+x) would put the gripper beyond the arm's reach, so choose among the other three
        goals = [nearest_equivalent(g, nut_yaw, 2 * math.pi) for g in self.goal_yaws]
        self.nut_goal_yaw = min(goals, key=lambda g: abs(g - nut_yaw))
        self.done_gripper = OPEN

    def _handle(self, env: ViewpointEnv) -> np.ndarray:
        return np.array(env.sim.data.site_xpos[self.handle_id])

    def _nut(self, env: ViewpointEnv) -> tuple[np.ndarray, np.ndarray]:
        return np.array(env.sim.data.body_xpos[self.nut_id]), body_rotation(env.sim, self.nut_id)

    def _approach(self, env: ViewpointEnv) -> np.ndarray:
        action, dist = self._servo(env, above(self._handle(env), self.hover), self.rot, OPEN)
        if dist < 0.01 or self.phase_steps > 60:
            self._goto("descend")
        return action

    def _descend(self, env: ViewpointEnv) -> np.ndarray:
        action, dist = self._servo(env, above(self._handle(env), 0.0), self.rot, OPEN, speed=0.015)
        if dist < 0.005 or self.phase_steps > 50:
            self._goto("grasp")
        return action

    def _grasp(self, env: ViewpointEnv) -> np.ndarray:
        action = self._hold(env, CLOSE)
        if self.phase_steps >= 10:
            self._goto("lift")
        return action

    def _nut_servo(self, env: ViewpointEnv, nut_target: np.ndarray, speed: float) -> tuple[np.ndarray, float]:
        """Move and turn the gripper so the held nut goes to ``nut_target``, level, yaw on the peg's."""
        pos, rot = self._grip_site(env)
        nut_pos, nut_rot = self._nut(env)
        level = Rotation.from_euler("z", self.nut_goal_yaw).as_matrix()
        turn = Rotation.from_matrix(level @ nut_rot.T)  # turns the nut (and the gripper) into place
        action, dist = self._servo(env, pos + (nut_target - nut_pos), turn.as_matrix() @ rot, CLOSE, speed=speed)
        return action, dist

    def _lift(self, env: ViewpointEnv) -> np.ndarray:
        nut_pos, _ = self._nut(env)
        action, dist = self._nut_servo(env, np.array([nut_pos[0], nut_pos[1], self.carry_nut_z]), 0.02)
        if dist < 0.02 or self.phase_steps > 60:
            self._goto("carry")
        return action

    def _carry(self, env: ViewpointEnv) -> np.ndarray:
        target = np.array([self.peg[0], self.peg[1], self.carry_nut_z])
        action, dist = self._nut_servo(env, target, 0.025)
        if dist < 0.004 or self.phase_steps > 120:
            self._goto("lower")
        return action

    def _lower(self, env: ViewpointEnv) -> np.ndarray:
        target = np.array([self.peg[0], self.peg[1], self.release_nut_z])
        action, dist = self._nut_servo(env, target, 0.01)
        if dist < 0.005 or self.phase_steps > 60:
            self._goto("release")
        return action

    def _release(self, env: ViewpointEnv) -> np.ndarray:
        action = self._hold(env, OPEN)
        if self.phase_steps >= 10:
            self._goto("retreat")
        return action

    def _retreat(self, env: ViewpointEnv) -> np.ndarray:
        pos, rot = self._grip_site(env)
        action, _ = self._servo(env, above(pos, 0.05), rot, OPEN, speed=0.02)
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


@dataclass
class EpisodeRecord:
    """One recorded episode, robomimic-style: ``states[t]`` and ``obs[k][t]`` are seen before ``actions[t]``."""

    seed: int
    states: np.ndarray  # (T, state_dim) flattened simulator states
    actions: np.ndarray  # (T, 7)
    rewards: np.ndarray  # (T,)
    dones: np.ndarray  # (T,) 1 at the last step
    success: bool
    obs: dict[str, np.ndarray] = field(default_factory=dict)  # (T, ...) per key of LOW_DIM_KEYS and "object"
    model_xml: str = ""

    @property
    def num_samples(self) -> int:
        return len(self.actions)


def run_expert_episode(
    env: ViewpointEnv, expert: ScriptedExpert, seed: int, *, hold_steps: int = 0, max_steps: int | None = None
) -> EpisodeRecord:
    """Reset ``env`` to scene ``seed`` and let ``expert`` act until success (+ ``hold_steps``) or the horizon."""
    horizon = env.task.horizon if max_steps is None else max_steps
    obs = env.reset(seed=seed)
    expert.reset(env)
    states, actions, rewards = [], [], []
    low_dim: dict[str, list[np.ndarray]] = {k: [] for k in (*LOW_DIM_KEYS, OBJECT_KEY)}
    success, after_success = False, 0
    for _ in range(horizon):
        states.append(env.get_state())
        for key in LOW_DIM_KEYS:
            low_dim[key].append(np.array(obs[key], dtype=float))
        low_dim[OBJECT_KEY].append(np.array(obs["object-state"], dtype=float))
        action = np.asarray(expert.act(env, obs), dtype=float)
        obs, reward, _done, _info = env.step(action)
        actions.append(action)
        rewards.append(reward)
        success = success or env.is_success()
        if success:
            after_success += 1
            if after_success > hold_steps:
                break
    dones = np.zeros(len(actions))
    dones[-1] = 1.0
    return EpisodeRecord(
        seed=seed,
        states=np.array(states),
        actions=np.array(actions),
        rewards=np.array(rewards, dtype=float),
        dones=dones,
        success=success,
        obs={k: np.array(v) for k, v in low_dim.items()},
        model_xml=env.env.sim.model.get_xml(),
    )
