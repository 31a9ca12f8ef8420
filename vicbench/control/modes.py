"""Locomotion and manipulation modes of the whole-body controller.

A mode fixes the weight matrix H of eq. (3)-(4) (``W = H^T M^-1 H``) and the
joint stiffness K0 of the secondary task ``tau0 = -D0 qd - K0 (q - q0)``;
``q0`` is the configuration at the moment of the switch (paper, sec. IV-A).
A high base weight makes base torque expensive, so the arm does the work
(manipulation); a high arm weight hands the motion to the base (locomotion).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from vicbench.validation import check_range


class MotionMode(enum.IntEnum):
    """Motion mode selected with the interface's mode button."""

    MANIPULATION = 0
    LOCOMOTION = 1


@dataclass(frozen=True)
class ModeParams:
    """Weights and joint stiffness of one motion mode.

    ``h_base`` and ``h_arm`` are the diagonal entries of H on the 3 base and 7
    arm DoFs; ``k0`` is the joint stiffness of the secondary task (N m/rad
    on the arm, N/m or N m/rad on the base DoFs), ``d0`` its damping (N m s/rad).
    Defaults: the paper's manipulation mode; :data:`LOCOMOTION_DEFAULT` holds
    its locomotion mode.
    """

    h_base: float = 10.0
    h_arm: float = 2.0
    k0: float = 2.0
    d0: float = 2.0 * math.sqrt(2.0)

    def __post_init__(self) -> None:
        check_range("ModeParams.h_base", self.h_base, 0.0, 1e6, low_inclusive=False)
        check_range("ModeParams.h_arm", self.h_arm, 0.0, 1e6, low_inclusive=False)
        check_range("ModeParams.k0", self.k0, 0.0, 1e5)
        check_range("ModeParams.d0", self.d0, 0.0, 1e5)


MANIPULATION_DEFAULT = ModeParams(h_base=10.0, h_arm=2.0, k0=2.0, d0=2.0 * math.sqrt(2.0))
"""Paper: H = diag(10 * 1_nb, 2 * 1_na), K0 = 2 * 1_n; D0 = 2 sqrt(K0) (our choice, unit inertia)."""

LOCOMOTION_DEFAULT = ModeParams(h_base=2.0, h_arm=10.0, k0=50.0, d0=2.0 * math.sqrt(50.0))
"""Paper: H = diag(2 * 1_nb, 10 * 1_na), K0 = 50 * 1_n; D0 = 2 sqrt(K0) (our choice, unit inertia)."""
