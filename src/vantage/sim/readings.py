"""The readings of privileged simulator state the scripted experts act on: the grip site's pose and
velocity, the fingers' opening, a body's pose, a site's position, a pick-and-place goal.

World frame, metres and rotation matrices; copies, so a caller cannot edit the simulation. A mixin of
:class:`~vantage.sim.env.ViewpointEnv`, which gives it ``env`` (the robosuite environment), ``sim``
and ``task``; with the environment module, the one place that knows robosuite's robot and task fields.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from vantage.errors import VantageError


class PrivilegedReadings:
    """Privileged state of the simulation a :class:`~vantage.sim.env.ViewpointEnv` runs."""

    env: Any
    sim: Any
    task: Any

    def grip_site_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Position (3,) and orientation (3 × 3: x closes the fingers, z is the approach) of the grip site."""
        sid = self._robot.eef_site_id["right"]
        return np.array(self.sim.data.site_xpos[sid]), np.array(self.sim.data.site_xmat[sid]).reshape(3, 3)

    def grip_site_velocity(self) -> np.ndarray:
        """The grip site's linear velocity (m/s)."""
        sid = self._robot.eef_site_id["right"]
        return np.array(self.sim.data.get_site_xvelp(self.sim.model.site_id2name(sid)))

    def finger_opening(self) -> float:
        """The distance the fingers' joints hold apart (m): ~1 mm closed on nothing, more on an object."""
        joints = self._robot.gripper["right"].joints
        q = [self.sim.data.qpos[self.sim.model.get_joint_qpos_addr(name)] for name in joints]
        return float(q[0] - q[1])

    def body_pose(self, body: str) -> tuple[np.ndarray, np.ndarray]:
        """Position (3,) and orientation (3 × 3) of the model's body named ``body``."""
        bid = self.sim.model.body_name2id(body)
        return np.array(self.sim.data.body_xpos[bid]), np.array(self.sim.data.body_xmat[bid]).reshape(3, 3)

    def site_position(self, site: str) -> np.ndarray:
        """Position (3,) of the model's site named ``site``."""
        return np.array(self.sim.data.site_xpos[self.sim.model.site_name2id(site)])

    def placement_goal(self, obj: str) -> np.ndarray:
        """Where a pick-and-place task wants ``obj`` (e.g. ``"can"``): its compartment's centre (3,)."""
        placements = getattr(self.env, "target_bin_placements", None)
        if placements is None:
            raise VantageError(f"{self.task.name} has no placement goals: only pick-and-place tasks do")
        return np.array(placements[self.env.object_to_id[obj]], dtype=float)

    @property
    def _robot(self) -> Any:
        return self.env.robots[0]
