"""One OSC arm's torques between actions, compiled into one call: robosuite's arithmetic without Python's.

robosuite's ``OperationalSpaceController`` (``update`` then ``run_controller``) makes about thirty
small NumPy calls per substep around its compiled ``opspace_matrices``; at 24 substeps an action
their interpreter overhead costs more than the maths. :func:`osc_arm_torques` performs the same
operations in the same order, compiled with numba as robosuite compiles its own control maths:
the same BLAS calls for every product, robosuite's own ``orientation_error``, ``opspace_matrices``
and ``nullspace_torques`` fed arrays of the memory layouts robosuite feeds them, IEEE arithmetic (no
fast-math, so nothing is reordered or fused). The results are bit-identical to robosuite's; the
tests step both side by side and compare every state.

This module imports robosuite; :mod:`vantage.sim.lean_control` imports it on first use.

The law (Khatib 1987): with task-space errors e (pose) and ė (velocity),
F = Λ (kp ∘ e + kd ∘ ė) (Λ the operational-space inertia, per block when uncoupled),
τ = Jᵀ F + h(q, q̇) + Nᵀ M (kn (q₀ − q) − 2 √kn q̇) with N the dynamically consistent nullspace projector.
"""

from __future__ import annotations

import numba
import numpy as np
from robosuite.utils.control_utils import nullspace_torques, opspace_matrices, orientation_error


@numba.njit(cache=True)
def osc_arm_torques(
    site_xpos: np.ndarray,
    site_xmat: np.ndarray,
    ref_id: int,
    base_id: int,
    jacp: np.ndarray,
    jacr: np.ndarray,
    base_jacp: np.ndarray,
    base_jacr: np.ndarray,
    qpos: np.ndarray,
    qvel: np.ndarray,
    qfrc_bias: np.ndarray,
    mass_matrix: np.ndarray,
    qpos_index: np.ndarray,
    qvel_index: np.ndarray,
    goal_pos: np.ndarray,
    goal_ori: np.ndarray,
    kp: np.ndarray,
    kd: np.ndarray,
    base_frame: bool,
    uncoupling: bool,
    initial_joint: np.ndarray,
) -> np.ndarray:
    """The arm's torques before clipping: robosuite's ``update()`` and ``run_controller()``.

    ``jacp``/``jacr`` and ``base_jacp``/``base_jacr`` are the reference and base sites' Jacobians
    (``mj_jacSite``) and ``mass_matrix`` the arm's block of the full mass matrix, in the layout
    robosuite's gather gives it; the indices are the arm's joints in ``qpos`` and ``qvel``.
    """
    ref_pos = site_xpos[ref_id]
    ref_ori_mat = site_xmat[ref_id].reshape((3, 3))
    ref_pos_vel = np.dot(jacp, qvel)
    ref_ori_vel = np.dot(jacr, qvel)
    J_pos = jacp[:, qvel_index]
    J_ori = jacr[:, qvel_index]
    J_full = np.empty((6, J_pos.shape[1]))
    J_full[:3] = J_pos
    J_full[3:] = J_ori
    # run_controller(), goal in the arm's base frame or in the world
    if base_frame:
        origin_pos = site_xpos[base_id]
        origin_ori = site_xmat[base_id].reshape((3, 3))
        desired_world_pos = origin_pos + np.dot(origin_ori, goal_pos)
        desired_world_ori = np.dot(origin_ori, goal_ori)
    else:
        desired_world_pos = goal_pos.copy()
        desired_world_ori = goal_ori.copy()
    ori_error = orientation_error(desired_world_ori, ref_ori_mat)
    position_error = desired_world_pos - ref_pos
    vel_pos_error = -(ref_pos_vel - np.dot(base_jacp, qvel))
    desired_force = np.multiply(position_error, kp[0:3]) + np.multiply(vel_pos_error, kd[0:3])
    vel_ori_error = -(ref_ori_vel - np.dot(base_jacr, qvel))
    desired_torque = np.multiply(ori_error, kp[3:6]) + np.multiply(vel_ori_error, kd[3:6])
    lambda_full, lambda_pos, lambda_ori, nullspace_matrix = opspace_matrices(mass_matrix, J_full, J_pos, J_ori)
    if uncoupling:
        decoupled_wrench = np.concatenate((np.dot(lambda_pos, desired_force), np.dot(lambda_ori, desired_torque)))
    else:
        decoupled_wrench = np.dot(lambda_full, np.concatenate((desired_force, desired_torque)))
    torques = np.dot(J_full.T, decoupled_wrench) + qfrc_bias[qvel_index]
    torques += nullspace_torques(mass_matrix, nullspace_matrix, initial_joint, qpos[qpos_index], qvel[qvel_index])
    return torques
