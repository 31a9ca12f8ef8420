"""The impact-aware extension of OS (a labelled extension, not the paper's method).

The paper's interaction model (eq. 10) is ``F_ext = K e + D xd``: it has no inertia, so the QP's
``|F_ext| <= F_max`` row cannot see the force a moving table puts through the end-effector's mass,
and it does not know when the pad has left the table. :class:`ImpactGuard` adds both to the decision
that the QP of eq. (17) made, along z:

1. **Preload for the surface's acceleration**: a table that accelerates down at ``a`` leaves the pad
   unless the end-effector is pressed with at least ``Lambda_z a`` (``Lambda_z`` its Cartesian inertia,
   eq. 9, at the start pose). During a stroke, ``k_z`` is raised so that ``k_z e_z + d_z xd_z`` reaches
   ``Lambda_z a_env + preload_margin``, with ``a_env`` a peak-hold envelope (decay
   ``envelope_time_constant`` s) of the end-effector's acceleration (finite difference of the observed
   velocity, first-order filtered over ``accel_time_constant`` s).
2. **Inertia in the F_max row**: the predicted force is ``k_z e_z + d_z xd_z + Lambda_z a_z``; ``k_z``
   is capped so that it stays below ``(1 - force_margin) F_max,z`` (the cap wins over the preload).
3. Optionally (``airborne_soft``, off by default), when the force estimate says the pad has left the
   table during a stroke (``F_hat_z`` below ``contact_force``), ``k_z = k_min`` to slow the closing
   speed; ``experiments/impact_study.py`` measured it to raise the peak force, hence off.
4. **Passivity is kept**: if the new ``k`` violates the tank row of eq. (17) it is moved towards
   ``k_min`` along the segment (the row is linear in ``k`` and ``k_min`` always satisfies it while the
   tank is above its floor), so the tank constraint holds exactly as for the paper's OS.

What the preload and the cap do on the paper's 2.1 Hz shake (contact losses, peak force against F_max)
is measured by ``experiments/impact_study.py`` and reported in ``experiments/REPORT.md`` ("The 2.1 Hz
shake" and "Extension: impact-aware OS"); the numbers live there, not here, so they cannot go stale.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from vicbench.errors import ConfigError
from vicbench.optimize import StiffnessQPParams
from vicbench.policies.env_access import start_configuration
from vicbench.validation import check_range

__all__ = ["ImpactGuard", "cartesian_inertia_z"]


def cartesian_inertia_z(env: Any) -> float:
    """``Lambda_z`` [kg] of the end-effector at the environment's start pose: ``(J M^-1 J^T)^-1`` over the arm.

    The base is velocity-servoed (stiff), so only the arm's joints move the end-effector on impact.
    """
    inner = getattr(env, "unwrapped", env)
    loop = getattr(inner, "loop", None)
    start = start_configuration(env)
    if loop is None or start is None:
        raise ConfigError(
            "OS impact_aware: this environment exposes no robot model; pass inertia=<Lambda_z in kg> explicitly"
        )
    live = loop.controller.terms
    terms = type(live)(live.model)  # its own data: the environment's cached terms stay untouched
    q = np.concatenate([np.zeros(3), start])
    terms.update(q, np.zeros_like(q))
    m_arm = terms.symmetric_arm_inertia()
    j_arm = terms.jacobian[:3, 3:]
    lam = np.linalg.inv(j_arm @ np.linalg.solve(m_arm, j_arm.T))
    return float(lam[2, 2])


class ImpactGuard:
    """Adjusts OS's ``k_z`` for impacts and contact loss (see the module docstring).

    Args:
        params: the QP/tank parameters of the policy.
        dt: time between decisions, s.
        inertia: ``Lambda_z`` [kg].
        contact_force: ``F_hat_z`` below this (N) with ``F_d,z`` above it means the pad is off the table.
        force_margin: fraction of ``F_max,z`` kept free for what the model does not predict.
        accel_time_constant: filter of the acceleration estimate, s.
        preload: raise ``k_z`` to press with ``Lambda_z a_env + preload_margin`` (N) during strokes.
        envelope_time_constant: decay of the acceleration envelope ``a_env``, s.
        airborne_soft: ``k_z = k_min`` while the pad is off the table in a stroke.
        inertial_cap: cap ``k_z`` by the F_max row with the inertial term.
    """

    def __init__(
        self,
        params: StiffnessQPParams,
        dt: float,
        inertia: float,
        *,
        contact_force: float = 2.0,
        force_margin: float = 0.2,
        accel_time_constant: float = 0.02,
        preload: bool = True,
        preload_margin: float = 3.0,
        envelope_time_constant: float = 1.0,
        airborne_soft: bool = False,
        inertial_cap: bool = True,
    ) -> None:
        self.params = params
        self.dt = float(dt)
        self.inertia = check_range("OS.inertia", inertia, 0.01, 1000.0)
        self.contact_force = check_range("OS.contact_force", contact_force, 0.0, 60.0)
        self.force_margin = check_range("OS.force_margin", force_margin, 0.0, 0.9)
        tau = check_range("OS.accel_time_constant", accel_time_constant, 0.0, 1.0)
        self._alpha = 1.0 if tau == 0.0 else 1.0 - float(np.exp(-self.dt / tau))
        self.preload = bool(preload)
        self.preload_margin = check_range("OS.preload_margin", preload_margin, 0.0, 60.0)
        tau_env = check_range("OS.envelope_time_constant", envelope_time_constant, 1e-3, 60.0)
        self._decay = float(np.exp(-self.dt / tau_env))
        self.airborne_soft = bool(airborne_soft)
        self.inertial_cap = bool(inertial_cap)
        self._k_min = np.array(params.k_min, dtype=np.float64)
        self._k_max = np.array(params.k_max, dtype=np.float64)
        self.reset()

    def reset(self) -> None:
        """Forget the velocity history and the counters."""
        self._prev_vel: float | None = None
        self.accel = 0.0
        self.envelope = 0.0
        self.counts = {"impact_airborne": 0, "impact_capped": 0, "impact_preloaded": 0, "impact_tank_scaled": 0}

    def adjust(self, obs: Any, k: np.ndarray, damping_force: np.ndarray) -> np.ndarray:
        """The guarded stiffness for this decision (a new array).

        ``damping_force``: the QP's damping term ``D xd`` [N] (eq. 16's ``2 zeta sqrt(k_prev) xd`` or the
        applied ``D_prev xd``), so that the tank row is the QP's own.
        """
        vz = float(np.asarray(obs["vel"], dtype=np.float64)[2])
        if self._prev_vel is not None:
            raw = (vz - self._prev_vel) / self.dt
            self.accel += self._alpha * (raw - self.accel)
        self._prev_vel = vz
        self.envelope = max(abs(self.accel), self.envelope * self._decay)
        out = np.array(k, dtype=np.float64)
        f_hat = float(np.asarray(obs["force_est"], dtype=np.float64)[2])
        f_d = float(np.asarray(obs["ref_force"], dtype=np.float64)[2])
        phase = float(np.asarray(obs["phase"], dtype=np.float64).reshape(-1)[0])
        in_stroke = phase >= 0.0 and int(phase) % 2 == 0 and f_d > self.contact_force
        k_min_z, k_max_z = self._k_min[2], self._k_max[2]
        e_z = float(np.asarray(obs["pos_error"], dtype=np.float64)[2])
        damping_z = float(damping_force[2])
        airborne = in_stroke and f_hat < self.contact_force
        if airborne and self.airborne_soft:
            out[2] = k_min_z
            self.counts["impact_airborne"] += 1
        elif in_stroke and self.preload and e_z > 1e-9:
            # Press at least as hard as the surface's recent acceleration needs to keep the pad on it.
            keep = (self.inertia * self.envelope + self.preload_margin - damping_z) / e_z
            if keep > out[2]:
                out[2] = min(keep, k_max_z)
                self.counts["impact_preloaded"] += 1
        if not airborne and self.inertial_cap:
            limit = (1.0 - self.force_margin) * float(self.params.F_max[2])
            other = damping_z + self.inertia * self.accel
            if e_z > 1e-9 and out[2] * e_z + other > limit:
                out[2] = float(np.clip((limit - other) / e_z, k_min_z, k_max_z))
                self.counts["impact_capped"] += 1
        return self._keep_tank_row(obs, out, damping_force)

    def _keep_tank_row(self, obs: Any, k: np.ndarray, damping_force: np.ndarray) -> np.ndarray:
        """Move ``k`` towards ``k_min`` until eq. (13)'s prediction stays at or above ``eps`` (no-op if it does)."""
        tank = float(np.asarray(obs["tank_energy"], dtype=np.float64).reshape(-1)[0])
        e = np.asarray(obs["pos_error"], dtype=np.float64)
        xd = np.asarray(obs["vel"], dtype=np.float64)
        tp = self.params.tank
        if tank <= tp.eps:
            return self._k_min.copy()
        sigma = 0.0 if (tp.T_max is not None and tank >= tp.T_max) else 1.0
        base = tank + self.dt * sigma * float(np.sum(np.asarray(damping_force, dtype=np.float64) * xd))
        slope = self.dt * (k - self._k_min) * e * xd
        predicted = base + float(np.sum(slope))
        if predicted >= tp.eps:
            return k
        # base >= tank > eps at k = k_min, so the crossing lies inside the segment.
        lam = (base - tp.eps) / (base - predicted)
        self.counts["impact_tank_scaled"] += 1
        return self._k_min + lam * (k - self._k_min)
