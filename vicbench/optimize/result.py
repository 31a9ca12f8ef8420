"""Result types of the stiffness QP: status, per-axis active bound, results.

:class:`StiffnessQPResult` is a :class:`~typing.NamedTuple` (cheap to build in
the 1 kHz control loop); :class:`HorizonResult` is its N-step counterpart.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import NamedTuple

import numpy as np

from vicbench.optimize.params import Vec3

__all__ = ["ActiveBound", "HorizonResult", "SolveStatus", "StiffnessQPResult"]


class SolveStatus(StrEnum):
    """How a stiffness was obtained. Members compare equal to their string value.

    * ``OPTIMAL`` (``"optimal"``): the unique optimum of eq. (17) (or (7) for N > 1).
    * ``TANK_DEPLETED`` (``"tank_depleted"``): ``T_prev <= eps``, so the paper
      prescribes ``k = k_min`` (Sec. III-C) and no QP is solved.
    * ``INFEASIBLE_RELAXED`` (``"infeasible_relaxed"``): the constraints had no
      common point; the documented relaxation of
      :mod:`vicbench.optimize.problem` was applied (force bound violated as
      little as possible on the offending axes, or ``k = k_min`` when the tank
      row cannot be met). ``k`` is still within ``[k_min, k_max]`` and the tank
      stays above its floor.
    """

    OPTIMAL = "optimal"
    TANK_DEPLETED = "tank_depleted"
    INFEASIBLE_RELAXED = "infeasible_relaxed"

    @classmethod
    def of(cls, *, depleted: bool, tank_infeasible: bool, force_relaxed: bool) -> SolveStatus:
        """The status of an instance (step or window) with these feasibility facts."""
        if depleted:
            return cls.TANK_DEPLETED
        if tank_infeasible or force_relaxed:
            return cls.INFEASIBLE_RELAXED
        return cls.OPTIMAL


class ActiveBound(StrEnum):
    """Which bound on one axis holds with equality at the returned stiffness.

    Stiffness bounds win ties (when ``k_j = k_min_j`` and also ``F_j = -F_max_j``
    the axis reports ``K_MIN``).

    * ``NONE`` (``"none"``): interior.
    * ``K_MIN`` / ``K_MAX`` (``"k_min"`` / ``"k_max"``): stiffness bound.
    * ``F_MIN`` / ``F_MAX`` (``"f_min"`` / ``"f_max"``): ``F_ext_j = -F_max_j`` / ``+F_max_j``.
    """

    NONE = "none"
    K_MIN = "k_min"
    K_MAX = "k_max"
    F_MIN = "f_min"
    F_MAX = "f_max"


class StiffnessQPResult(NamedTuple):
    """Solution of one N = 1 stiffness QP step.

    Attributes:
        k: stiffness per axis (x, y, z) [N/m], always within ``[k_min, k_max]``.
            A tuple of three floats; ``np.asarray(result.k)`` gives an array.
        status: :class:`SolveStatus`.
        active: per-axis :class:`ActiveBound` at ``k``.
        tank_active: ``True`` when the tank row holds with equality (multiplier > 0).
        energy: predicted tank energy after the step,
            ``T_prev + dt * (sigma xd^T D xd + sum_j (k_j - k_min_j) e_j xd_j)`` [J]
            (the port term is 0 when the tank is depleted).
        cost: objective ``0.5 (||F_ext(k) - F_d||_Q^2 + ||k - k_min||_R^2)`` at ``k``.
        tank_multiplier: Lagrange multiplier of the tank row written as
            ``T_new(k) - eps >= 0`` [cost units per J]; ``0.0`` when inactive,
            ``nan`` where not reported by the backend.
        solver: name of the solver that produced the result.
    """

    k: Vec3
    status: SolveStatus
    active: tuple[ActiveBound, ActiveBound, ActiveBound]
    tank_active: bool
    energy: float
    cost: float
    tank_multiplier: float
    solver: str

    @property
    def k_array(self) -> np.ndarray:
        """``k`` as a fresh float64 array of shape (3,) [N/m]."""
        return np.array(self.k, dtype=np.float64)

    @property
    def active_constraints(self) -> frozenset[str]:
        """Names of active constraints, e.g. ``{"k_min[0]", "f_max[2]", "tank"}``."""
        names = {f"{b.value}[{j}]" for j, b in enumerate(self.active) if b is not ActiveBound.NONE}
        if self.tank_active:
            names.add("tank")
        return frozenset(names)


@dataclass(frozen=True, eq=False)
class HorizonResult:
    """Solution of the N-step horizon QP (eq. 7) with the tank propagated over the window.

    Attributes:
        k: stiffness per step and axis, shape (N, 3) [N/m], within ``[k_min, k_max]``.
        status: :class:`SolveStatus` of the whole window.
        active: per step, per axis :class:`ActiveBound`.
        tank_active: shape (N,), ``True`` where the tank row of step i is at its floor.
        energy: predicted tank energy after each step, shape (N,) [J].
        cost: total objective (sum over the window).
        solver: name of the solver that produced the result.
    """

    k: np.ndarray
    status: SolveStatus
    active: tuple[tuple[ActiveBound, ActiveBound, ActiveBound], ...]
    tank_active: np.ndarray
    energy: np.ndarray
    cost: float
    solver: str

    @property
    def horizon(self) -> int:
        """Number of steps N in the window."""
        return int(self.k.shape[0])
