"""The mobile base as a virtual mass-damper (paper eq. (1), top rows).

MOCA's platform is velocity controlled. The whole-body controller computes a
virtual torque ``tau_m`` on the three base DoFs; the base's commanded velocity
is the state of ``M_v qdd_m + D_v qd_m = tau_m``, integrated at the control
rate (semi-implicit Euler, exact for the damping term's stability at any dt).

The paper gives no values for M_v and D_v. The defaults of
:class:`vicbench.control.params.ControllerParams` (60 kg, 60 kg, 15 kg m^2 and
300 N s/m, 300 N s/m, 60 N m s/rad) give the platform a time constant
M_v / D_v = 0.2-0.25 s, an order of magnitude slower than the arm's impedance
(k = 500 N/m on a few kg: ~0.05 s), as a base driven at a lower rate is.
"""

from __future__ import annotations

import numpy as np


class VirtualBase:
    """Integrates the base's virtual dynamics into a velocity command."""

    def __init__(self, mass: np.ndarray, damping: np.ndarray, velocity_limit: np.ndarray) -> None:
        self._mass = np.array(mass, dtype=float)
        self._damping = np.array(damping, dtype=float)
        self._limit = np.array(velocity_limit, dtype=float)
        self._neg_limit = -self._limit
        self.velocity = np.zeros(3)
        self._dt = -1.0
        self._a = self._b = np.zeros(3)

    def reset(self, velocity: np.ndarray | None = None) -> None:
        """Set the commanded base velocity (default: at rest)."""
        self.velocity = np.zeros(3) if velocity is None else np.array(velocity, dtype=float)

    def step(self, tau: np.ndarray, dt: float) -> np.ndarray:
        """Advance by ``dt`` under virtual torque ``tau``; return the velocity command (a new array).

        Semi-implicit: ``(M_v + dt D_v) v+ = M_v v + dt tau``, unconditionally
        stable in the damping term; the result is clipped to the platform's
        velocity limit.
        """
        if dt != self._dt:  # coefficients of the update for this step length
            den = self._mass + dt * self._damping
            self._a, self._b, self._dt = self._mass / den, dt / den, dt
        v = np.minimum(np.maximum(self._a * self.velocity + self._b * tau, self._neg_limit), self._limit)
        self.velocity = v
        return v
