"""External force from joint torques: the generalized-momentum observer.

For the whole-body dynamics ``M qdd + C qd + g = tau + tau_ext`` the
generalized momentum ``p = M qd`` obeys ``pdot = tau + C^T qd - g + tau_ext``
(using ``Mdot = C + C^T``). The observer (De Luca et al.)

    r(t) = K_o ( p(t) - p(0) - int_0^t (tau + C^T qd - g + r) ds )

is a first-order filter of the true external torque, ``rdot = K_o (tau_ext - r)``,
and needs no acceleration. MOCA's arm has joint torque sensors and its base
has none, so the observer runs on the seven arm rows; the arm rows of the
full 10-DoF model carry the base-arm coupling. The Cartesian wrench at the
TCP is the least-squares solution of ``J_a^T F = r``; its force part is the
estimate ``F_ext_hat`` (sign: force exerted on the end-effector, DESIGN.md
sec. 3). The human's wrench at the handle, measured by the interface's F/T
sensor, is subtracted to decouple the two, as on the real robot.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from vicbench.errors import ConfigError
from vicbench.robot.description import TCP_LINK


class MomentumObserver:
    """Generalized-momentum observer of the arm's external torques and the TCP force."""

    def __init__(self, model: pin.Model, gain: float = 100.0, frame: str = TCP_LINK) -> None:
        if not gain > 0:
            raise ConfigError(f"MomentumObserver.gain: must be > 0 (1/s), got {gain}")
        self.model = model
        self.data = model.createData()
        self.gain = float(gain)
        self.frame_id = model.getFrameId(frame)
        self._integral = np.zeros(7)
        self._p0 = np.zeros(7)
        self.residual = np.zeros(7)
        self.wrench = np.zeros(6)
        # Pinocchio >= 3 fills the whole M in computeAllTerms; older versions only the upper triangle.
        probe = np.linspace(-0.5, 0.5, model.nq)
        pin.computeAllTerms(model, self.data, probe, probe)
        self._symmetric_m = bool(np.array_equal(self.data.M, self.data.M.T))

    def reset(self, q: np.ndarray, qd: np.ndarray) -> None:
        """Start observing at (q, qd); the estimate starts at zero."""
        self._p0 = (_symmetric(pin.crba(self.model, self.data, q)) @ qd)[3:]
        self._integral = np.zeros(7)
        self.residual = np.zeros(7)
        self.wrench = np.zeros(6)

    def update(self, q: np.ndarray, qd: np.ndarray, tau_arm: np.ndarray, dt: float) -> np.ndarray:
        """Advance by ``dt`` with the arm torque ``tau_arm`` applied over the step; return F_ext_hat (3,).

        Call it after the physics step, with the state reached and the torque that was applied.
        """
        model, data = self.model, self.data
        pin.computeAllTerms(model, data, q, qd)  # M, g and the joint Jacobians
        m_rows = data.M[3:, :] if self._symmetric_m else _symmetric(data.M)[3:, :]
        c = pin.computeCoriolisMatrix(model, data, q, qd)
        p = m_rows @ qd
        beta = c[:, 3:].T @ qd - data.g[3:]
        self._integral += (tau_arm + beta + self.residual) * dt
        self.residual = self.gain * (p - self._p0 - self._integral)
        pin.updateFramePlacement(model, data, self.frame_id)
        j_a = pin.getFrameJacobian(model, data, self.frame_id, pin.LOCAL_WORLD_ALIGNED)[:, 3:]
        # Least squares J_a^T F = r (7 equations, 6 unknowns): (J_a J_a^T) F = J_a r.
        _, wrench, info = lapack.dposv(j_a @ j_a.T, j_a @ self.residual)
        if info != 0:
            raise np.linalg.LinAlgError(f"momentum observer: arm Jacobian is singular (LAPACK info={info})")
        self.wrench = wrench
        return wrench[:3].copy()


def _symmetric(m: np.ndarray) -> np.ndarray:
    return np.triu(m) + np.triu(m, 1).T
