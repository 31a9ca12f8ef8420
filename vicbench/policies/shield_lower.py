"""The lower-only passivity shield (``NAME+shield-lower``): it pays the tank by softening, never by stiffening.

The Euclidean shield (:mod:`vicbench.policies.shield`, ``NAME+shield``)
projects a proposal ``p`` onto ``{k_min <= k <= k_max, T_pred(k) >= floor}``
and so may raise ``k_j`` on the axes where stiffness charges the tank
(``c_j > 0``) to pay for what it removes on draining ones: on the paper's
disturbed program it raised RL's mean k_x from 729 to 881 N/m
(``experiments/REPORT_rl.md``). This mode solves instead::

    minimise |k - p|^2   subject to   k_min <= k <= clip(p, k_min, k_max),   T_pred(k) >= floor

the same tank row (:func:`~vicbench.policies.shield.tank_row`, same reserve
and mass bound), with the proposal itself as the upper bound: the answer is
never stiffer than the proposal on any axis (a proposal below ``k_min`` or
above ``k_max`` is first clipped to the box, as the environment would).
It is still one half-space intersected with a box, so the exact solution is
:func:`~vicbench.policies.shield.project_onto_tank_set` with ``k_max`` replaced
by the clipped proposal: ``k = clip(p + lam c, k_min, p)`` with ``lam >= 0``,
i.e. only the draining axes (``c_j < 0``) are softened. When softening alone
cannot meet the row (or the port is closed) the answer is ``k_min`` on every
axis, whose port power is exactly zero, as with the Euclidean shield.

A proposal that already satisfies the row inside the box is returned
unchanged, bit for bit.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from vicbench.policies.protocol import StiffnessPolicy
from vicbench.policies.shield import DEFAULT_MASS, ShieldedPolicy, TankRow, project_onto_tank_set

__all__ = ["SHIELD_LOWER_SUFFIX", "LowerOnlyShieldedPolicy", "project_lower_only", "shielded_lower"]

SHIELD_LOWER_SUFFIX: str = "+shield-lower"
"""A policy name ending in this (``"RL+shield-lower"``) is built with the lower-only shield."""


def project_lower_only(proposal: Any, row: TankRow, k_max: Any) -> np.ndarray:
    """The closest ``k`` to ``proposal`` with ``k_min <= k <= clip(proposal)`` that satisfies ``row`` (docstring).

    Returns ``proposal`` itself when it lies in the box and satisfies the row, ``k_min`` when no
    softening satisfies it.
    """
    k_prop = np.asarray(proposal, dtype=np.float64)
    if k_prop.shape != (3,):
        k_prop = k_prop.reshape(3)
    lo = np.asarray(row.k_min, dtype=np.float64)
    hi = np.asarray(k_max, dtype=np.float64).reshape(3)
    if bool(np.all(k_prop >= lo) and np.all(k_prop <= hi)) and row.satisfied(k_prop):
        return k_prop
    p = np.minimum(np.maximum(k_prop, lo), hi)
    return project_onto_tank_set(p, row, p)


class LowerOnlyShieldedPolicy(ShieldedPolicy):
    """``policy`` with every proposal made passive by lowering stiffness only (:func:`project_lower_only`).

    Same arguments and :meth:`episode_stats` as :class:`~vicbench.policies.shield.ShieldedPolicy`.
    """

    suffix = SHIELD_LOWER_SUFFIX

    def _project(self, proposal: np.ndarray, row: TankRow) -> np.ndarray:
        return project_lower_only(proposal, row, self._k_max)


def shielded_lower(
    policy: StiffnessPolicy, env: Any, reserve: float | None = None, mass: float = DEFAULT_MASS
) -> LowerOnlyShieldedPolicy:
    """``policy`` made passive by the lower-only shield."""
    return LowerOnlyShieldedPolicy(policy, env, reserve=reserve, mass=mass)
