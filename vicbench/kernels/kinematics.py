"""TCP pose and world-aligned Jacobian from the joint-level model terms, compiled.

The model terms (:mod:`vicbench.kernels.rigid_body`, Pinocchio's ``data.oMi`` and ``data.J`` conventions)
hold the pose of the TCP frame's parent joint and the joint Jacobians in the world
frame (the linear rows give the velocity of the point at the world origin).
The TCP frame sits at the fixed placement ``(R_f, p_f)`` on its parent, and
every joint of the 10-DoF chain supports it, so

    x = R_i p_f + t_i,   R = R_i R_f,   J_lin[:, j] = J[:3, j] + J[3:, j] x x,   J_ang = J[3:]

which is ``updateFramePlacement`` and ``getFrameJacobian(..., LOCAL_WORLD_ALIGNED)``
without two Python calls and an allocation per tick (tested equal).
"""

from __future__ import annotations

import numpy as np

from vicbench.kernels.jit import kernel


@kernel
def tcp_kinematics(
    j_world: np.ndarray,
    rot_joint: np.ndarray,
    pos_joint: np.ndarray,
    frame: np.ndarray,
    pos: np.ndarray,
    rot: np.ndarray,
    jac: np.ndarray,
) -> None:
    """Fill ``pos`` (3,), ``rot`` (3, 3) and ``jac`` (6, n).

    ``frame`` (12,) is the frame placement on its joint: ``R_f`` row-major, then ``p_f``.
    """
    for i in range(3):
        acc = pos_joint[i]
        for k in range(3):
            acc += rot_joint[i, k] * frame[9 + k]
        pos[i] = acc
        for j in range(3):
            acc = 0.0
            for k in range(3):
                acc += rot_joint[i, k] * frame[3 * k + j]
            rot[i, j] = acc
    px, py, pz = pos[0], pos[1], pos[2]
    for c in range(j_world.shape[1]):
        wx, wy, wz = j_world[3, c], j_world[4, c], j_world[5, c]
        jac[0, c] = j_world[0, c] + (wy * pz - wz * py)
        jac[1, c] = j_world[1, c] + (wz * px - wx * pz)
        jac[2, c] = j_world[2, c] + (wx * py - wy * px)
        jac[3, c] = wx
        jac[4, c] = wy
        jac[5, c] = wz
