"""Per-tick model quantities the controller needs, from Pinocchio.

:class:`WholeBodyTerms` evaluates, for the 10-DoF configuration ``q`` and
velocity ``v`` (MuJoCo ordering), the arm block of the joint-space inertia
(the fixed-base arm inertia ``M_a(q_a)`` of eq. (1)), the bias torques
``C(q, v) v + g(q)`` (the arm rows are compensated by the controller), and
the tool-centre-point pose and its world-aligned 6 x 10 Jacobian
``[v; omega] = J qd``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from vicbench.robot.description import TCP_LINK


class WholeBodyTerms:
    """Pinocchio evaluation of M_a, bias, TCP pose and Jacobian for one (q, v)."""

    def __init__(self, model: pin.Model, frame: str = TCP_LINK) -> None:
        self.model = model
        self.data = model.createData()
        self.frame_id = model.getFrameId(frame)
        self.arm_inertia = np.zeros((7, 7))
        self.bias = np.zeros(model.nv)
        self.jacobian = np.zeros((6, model.nv))
        self.position = np.zeros(3)
        self.rotation = np.eye(3)

    def symmetric_arm_inertia(self) -> np.ndarray:
        """M_a as a full symmetric matrix (from its upper triangle)."""
        m = self.arm_inertia
        return np.triu(m) + np.triu(m, 1).T

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        """Evaluate every quantity at (q, v)."""
        model, data = self.model, self.data
        pin.computeAllTerms(model, data, q, v)  # crba, nle, joint Jacobians, kinematics
        # Upper triangle is what crba guarantees; consumers read only that (LAPACK 'U').
        self.arm_inertia = data.M[3:, 3:].copy()
        self.bias = data.nle.copy()
        placement = pin.updateFramePlacement(model, data, self.frame_id)
        self.position = placement.translation.copy()
        self.rotation = placement.rotation.copy()
        self.jacobian = pin.getFrameJacobian(model, data, self.frame_id, pin.LOCAL_WORLD_ALIGNED)
