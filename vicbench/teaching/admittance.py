"""The admittance-type physical interface (paper sec. III-A, eq. (6)).

The human's wrench ``lambda_h``, measured by the F/T sensor at the handle,
drives the equilibrium pose of the whole-body impedance controller through

    M_adm xdd_d + D_adm xd_d = lambda_h,

integrated at the control rate. Four buttons configure it: the admittance
level (low / medium / high: the paper's M_adm, D_adm per translational axis),
the motion mode (locomotion vs manipulation: switches H, K0 and q0 of the
controller together), and enabling/disabling rotations and translations.
Rotational admittance values are not given in the paper; ours
(:data:`ROTATIONAL_ADMITTANCE`) give the same time constant M/D as the
translational level.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from vicbench.control.modes import MotionMode
from vicbench.learning.demonstration import AdmittanceLevel
from vicbench.validation import as_vector


@dataclass(frozen=True)
class AdmittanceGains:
    """Mass (kg) and damping (N s/m) per translational axis of one admittance level."""

    mass: float
    damping: float


ADMITTANCE_LEVELS: dict[AdmittanceLevel, AdmittanceGains] = {
    AdmittanceLevel.LOW: AdmittanceGains(6.0, 40.0),
    AdmittanceLevel.MEDIUM: AdmittanceGains(4.0, 30.0),
    AdmittanceLevel.HIGH: AdmittanceGains(2.0, 20.0),
}
"""The paper's three levels (sec. IV-A)."""

ROTATIONAL_ADMITTANCE = 0.02
"""Rotational inertia and damping are the translational ones times this factor (kg m^2, N m s/rad)."""


@dataclass
class InterfaceButtons:
    """State of the four buttons."""

    level: AdmittanceLevel = AdmittanceLevel.HIGH
    mode: MotionMode = MotionMode.MANIPULATION
    rotations: bool = False
    translations: bool = True


class AdmittanceInterface:
    """Integrates eq. (6) into the desired pose x_d, R_d and twist (xd_d, omega_d)."""

    def __init__(self, dt: float) -> None:
        self.dt = float(dt)
        self.buttons = InterfaceButtons()
        self.x_d = np.zeros(3)
        self.xd_d = np.zeros(3)
        self.rot_d = np.eye(3)
        self.omega_d = np.zeros(3)

    def reset(self, x: np.ndarray, rot: np.ndarray, buttons: InterfaceButtons | None = None) -> None:
        """Start at rest at pose (x, rot)."""
        self.x_d = as_vector("AdmittanceInterface.reset.x", x, 3)
        self.rot_d = np.array(rot, dtype=float)
        self.xd_d = np.zeros(3)
        self.omega_d = np.zeros(3)
        self.buttons = buttons or InterfaceButtons()

    def step(self, wrench: np.ndarray) -> None:
        """Advance one control period under the measured human wrench (force N, torque N m), world frame.

        Semi-implicit Euler: ``(M + dt D) v+ = M v + dt lambda``; disabled parts hold still.
        """
        gains = ADMITTANCE_LEVELS[self.buttons.level]
        dt = self.dt
        if self.buttons.translations:
            m, d = gains.mass, gains.damping
            self.xd_d = (m * self.xd_d + dt * wrench[:3]) / (m + dt * d)
            self.x_d = self.x_d + dt * self.xd_d
        else:
            self.xd_d = np.zeros(3)
        if self.buttons.rotations:
            m, d = gains.mass * ROTATIONAL_ADMITTANCE, gains.damping * ROTATIONAL_ADMITTANCE
            self.omega_d = (m * self.omega_d + dt * wrench[3:]) / (m + dt * d)
            self.rot_d = pin.exp3(self.omega_d * dt) @ self.rot_d
        else:
            self.omega_d = np.zeros(3)
