"""The environment's reward, in one place.

Per decision (``n`` ticks, stiffness ``k`` held)::

    r = -( w_f * sum_ticks [stroke] ((F_z - F_d,z) / force_scale)^2 / n
           + w_p * sum_ticks (|x - x_d| / position_scale)^2 / n
           + w_k * sum_j (k_j - k_min_j) / (k_max_j - k_min_j) / 3 )
        - stop_penalty * [safety stop]

(weights :class:`~vicbench.envs.params.RewardWeights`). The two per-tick sums are accumulated by the compiled
tick (:func:`vicbench.kernels.env_tick.observe`, running state ``E_FORCE_SQ``, ``E_POS_SQ``, ``E_TICKS``);
:func:`decision_terms` reads them, :func:`weighted_reward` weights them. The RL reward
(:class:`vicbench.rl.reward.QPReward`) starts from the same :class:`DecisionTerms`
(``env.unwrapped.last_decision``), not from the weighted terms in ``info``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

from vicbench.envs.params import RewardWeights

__all__ = ["DecisionTerms", "decision_terms", "weighted_reward"]


class DecisionTerms(NamedTuple):
    """The unweighted sums of one decision.

    Attributes:
        ticks: ticks the decision ran (>= 1: a decision cut to 0 ticks counts as 1).
        force_sq: sum over its stroke ticks of ((F_z - F_d,z) / force_scale)^2 (true contact force).
        position_sq: sum over its ticks of (|x - x_d| / position_scale)^2.
        stiffness: sum over the axes of (k - k_min) / (k_max - k_min), the applied (clipped) k.
    """

    ticks: float
    force_sq: float
    position_sq: float
    stiffness: float

    @property
    def force_error(self) -> float:
        """Mean over the decision's ticks of the squared scaled force error (0 outside strokes)."""
        return self.force_sq / self.ticks


def decision_terms(
    ticks: float,
    force_sq: float,
    position_sq: float,
    k: Sequence[float],
    k_min: Sequence[float],
    inv_k_range: Sequence[float],
) -> DecisionTerms:
    """The terms of the decision whose ticks have run: its reward sums from the environment's running state
    (``E_TICKS``, ``E_FORCE_SQ``, ``E_POS_SQ``), ``k`` the applied stiffness, ``k_min`` and
    ``1 / (k_max - k_min)`` per axis (Python floats)."""
    k0, k1, k2 = k
    m0, m1, m2 = k_min
    w0, w1, w2 = inv_k_range
    # The dot product summed left to right in Python floats: the same bits as np.dot's three terms here, and
    # independent of the BLAS (a fused multiply-add there would change the last bit on another machine).
    stiffness = (k0 - m0) * w0 + (k1 - m1) * w1 + (k2 - m2) * w2
    return DecisionTerms(max(ticks, 1.0), force_sq, position_sq, stiffness)


def weighted_reward(terms: DecisionTerms, w: RewardWeights, stopped: bool) -> tuple[float, float, float, float]:
    """``(reward, force term, position term, stiffness term)``; the terms are the costs (>= 0) in the reward."""
    force_term = w.force * terms.force_sq / terms.ticks
    pos_term = w.position * terms.position_sq / terms.ticks
    k_term = w.stiffness * terms.stiffness / 3.0
    reward = -(force_term + pos_term + k_term) - (w.stop_penalty if stopped else 0.0)
    return reward, force_term, pos_term, k_term
