"""Inverse kinematics of the arm for a TCP pose (damped least squares, base fixed).

Used to place the robot at rest at the start pose of a task. Deterministic:
the same target and seed configuration give the same joint angles.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from vicbench.errors import VicbenchError
from vicbench.robot.description import TCP_LINK

TOOL_DOWN = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
"""TCP orientation with the tool axis pointing down and the pad's long side along world x."""


def solve_arm_ik(
    model: pin.Model,
    position: np.ndarray,
    rotation: np.ndarray,
    q_seed: np.ndarray,
    *,
    iterations: int = 500,
    tol: float = 1e-10,
    damping: float = 1e-6,
    posture_weight: float = 1e-3,
) -> np.ndarray:
    """Arm joint angles (7,) putting the TCP at (position, rotation); base from ``q_seed[:3]``.

    Damped least squares on the 6-D pose error with a small pull towards the
    seed posture (resolves the redundancy) and joint limits enforced by
    clipping. Raises :class:`VicbenchError` if the pose is not reached to 1e-6.
    """
    data = model.createData()
    fid = model.getFrameId(TCP_LINK)
    q = np.array(q_seed, dtype=float)
    lo, hi = model.lowerPositionLimit[3:] + 1e-3, model.upperPositionLimit[3:] - 1e-3
    target = pin.SE3(np.asarray(rotation, dtype=float), np.asarray(position, dtype=float))
    err_norm = np.inf
    for _ in range(iterations):
        pin.forwardKinematics(model, data, q)
        current = pin.updateFramePlacement(model, data, fid)
        err = np.concatenate([current.translation - target.translation, pin.log3(current.rotation @ target.rotation.T)])
        err_norm = float(np.linalg.norm(err))
        if err_norm < tol:
            break
        pin.computeJointJacobians(model, data, q)
        j = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:, 3:]
        jjt = j @ j.T + damping * np.eye(6)
        step = -j.T @ np.linalg.solve(jjt, err)
        null = np.eye(7) - j.T @ np.linalg.solve(jjt, j)
        step += null @ (posture_weight * (q_seed[3:] - q[3:]))
        q[3:] = np.clip(q[3:] + step, lo, hi)
    if err_norm > 1e-6:
        raise VicbenchError(f"IK did not reach the TCP pose {position} (residual {err_norm:.2e})")
    return q[3:].copy()
