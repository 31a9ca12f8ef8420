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
        self._at: bytes = b""  # (q, v) of the last evaluation, as bytes (exact, cheap to compare)
        # Pinocchio >= 3 fills the whole M in computeAllTerms; older versions only its upper triangle.
        probe = np.linspace(-0.5, 0.5, model.nq)
        pin.computeAllTerms(model, self.data, probe, probe)
        self.full_inertia_is_symmetric = bool(np.array_equal(self.data.M, self.data.M.T))

    def symmetric_arm_inertia(self) -> np.ndarray:
        """M_a as a full symmetric matrix (from its upper triangle)."""
        m = self.arm_inertia
        return np.triu(m) + np.triu(m, 1).T

    def invalidate(self) -> None:
        """Forget the cached state: the next :meth:`update` evaluates the model."""
        self._at = b""

    def full_inertia(self) -> np.ndarray:
        """The whole-body M(q) (10 x 10, symmetric) at the last update."""
        m = self.data.M
        return m if self.full_inertia_is_symmetric else np.triu(m) + np.triu(m, 1).T

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        """Evaluate every quantity at (q, v); a repeated call at the same (q, v) costs nothing.

        The plant's state after a physics step is read twice (the force observer,
        then the next control tick), so the cache halves the model evaluations.
        """
        key = q.tobytes() + v.tobytes()
        if key == self._at:
            return
        model, data = self.model, self.data
        pin.computeAllTerms(model, data, q, v)  # crba, nle, g, joint Jacobians, kinematics
        self._at = key
        # Upper triangle is what crba guarantees; consumers read only that (LAPACK 'U').
        self.arm_inertia = data.M[3:, 3:].copy()
        self.bias = data.nle.copy()
        placement = pin.updateFramePlacement(model, data, self.frame_id)
        self.position = placement.translation.copy()
        self.rotation = placement.rotation.copy()
        self.jacobian = pin.getFrameJacobian(model, data, self.frame_id, pin.LOCAL_WORLD_ALIGNED)
