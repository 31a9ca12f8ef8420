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
estimate ``F_ext_hat`` (sign: force exerted on the end-effector, docs/design.md
sec. 1). The human's wrench at the handle, measured by the interface's F/T
sensor, is subtracted to decouple the two, as on the real robot.

The update runs as a compiled kernel (:func:`vicbench.kernels.observer.observer_update`)
on the model evaluation it shares with the controller
(:class:`~vicbench.control.model_views.ModelViews`: one compiled rigid-body
pass per state, Pinocchio its oracle); :class:`~vicbench.control.numpy_observer.NumpyMomentumObserver`
is the NumPy oracle.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from vicbench.control.model_views import ModelViews
from vicbench.errors import ConfigError
from vicbench.kernels.tiers import kernels
from vicbench.robot.description import TCP_LINK

kern = kernels("observer")


class MomentumObserver:
    """Generalized-momentum observer of the arm's external torques and the TCP force."""

    def __init__(
        self, model: pin.Model, gain: float = 100.0, frame: str = TCP_LINK, views: ModelViews | None = None
    ) -> None:
        """``views``: share the controller's model evaluations (same model and frame) instead of recomputing."""
        if not gain > 0:
            raise ConfigError(f"MomentumObserver.gain: must be > 0 (1/s), got {gain}")
        self.model = model
        self.views = views if views is not None else ModelViews(model, frame)
        self.gain = float(gain)
        self.state = np.zeros(kern.S_SIZE)
        """Flat observer state: p0, the integral, the residual r, the TCP wrench (layout ``kernels.observer.S_*``)."""
        self.tcp = np.zeros(kern.O_SIZE)
        """TCP position and linear velocity at the state of the last update (layout ``kernels.observer.O_*``)."""

    @property
    def residual(self) -> np.ndarray:
        """(7,) the observer's estimate of the arm's external joint torques, N m."""
        return self.state[kern.S_RESIDUAL : kern.S_RESIDUAL + 7].copy()

    @property
    def wrench(self) -> np.ndarray:
        """(6,) the estimated external wrench at the TCP (force N, torque N m)."""
        return self.state[kern.S_WRENCH : kern.S_WRENCH + 6].copy()

    def reset(self, q: np.ndarray, qd: np.ndarray) -> None:
        """Start observing at (q, qd); the estimate starts at zero."""
        q = np.ascontiguousarray(q, dtype=np.float64)
        qd = np.ascontiguousarray(qd, dtype=np.float64)
        self.views.evaluate(q, qd)
        self.state[:] = 0.0
        p0 = np.empty(7)
        kern.momentum(self.views.mass_matrix, qd, p0)
        self.state[kern.S_P0 : kern.S_P0 + 7] = p0

    def advance(self, q: np.ndarray, qd: np.ndarray, tau_arm: np.ndarray, dt: float) -> None:
        """:meth:`update` without the returned copy (the estimate is in :attr:`state`)."""
        views = self.views
        views.evaluate(q, qd)  # M, g, C^T qd and the joint Jacobians, shared with the next tick
        ok = kern.observer_update(
            views.mass_matrix,
            views.gravity,
            views.coriolis_t_qd,
            views.joint_jacobians,
            views.joint_rotation,
            views.joint_translation,
            views.frame_placement,
            qd,
            tau_arm,
            self.gain,
            dt,
            self.state,
            self.tcp,
        )
        if not ok:
            raise np.linalg.LinAlgError("momentum observer: arm Jacobian is singular")

    def update(self, q: np.ndarray, qd: np.ndarray, tau_arm: np.ndarray, dt: float) -> np.ndarray:
        """Advance by ``dt`` with the arm torque ``tau_arm`` applied over the step; return F_ext_hat (3,).

        Call it after the physics step, with the state reached and the torque that was applied.
        """
        q = np.ascontiguousarray(q, dtype=np.float64)
        qd = np.ascontiguousarray(qd, dtype=np.float64)
        self.advance(q, qd, np.ascontiguousarray(tau_arm, dtype=np.float64), float(dt))
        return self.state[kern.S_WRENCH : kern.S_WRENCH + 3].copy()
