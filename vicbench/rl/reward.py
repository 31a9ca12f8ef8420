"""The RL reward: the terms the stiffness QP (eq. 17) trades off, so RL and OS optimise the same thing.

Per decision (``n`` ticks, stiffness ``k`` held), with ``F_s`` the force scale::

    r = -( mean_ticks [contact] ((F_z - F_d,z) / F_s)^2                      # the QP's Q-term, measured
           + sum_j (R_j / Q_j) ((k_j - k_min_j) / F_s)^2 )                   # the QP's R-term, same exchange rate
        - tank_penalty * [T < eps at the decision's end]                     # the QP's tank row (a hard row there)
        - stop_penalty * min(decisions left, stop_horizon) * [safety stop]   # the QP's |F| <= F_max rows

The force term is the true contact force against the GMR reference during the
strokes (the ``force_rmse_z`` metric, squared and scaled); the stiffness term
uses the QP's own ``Q`` and ``R`` from ``env.unwrapped.params.qp`` (with the
paper's Q = 3200, R = 1 an extra 800 N/m on one axis costs as much as 14 N of
force error). A safety stop costs ``stop_penalty`` for every decision it cuts
off, up to ``stop_horizon`` decisions (None: all of them, so ending an
episode early is never cheaper than finishing it). ``vicbench train``'s
default is ``stop_horizon = 100`` decisions, ``1 / (1 - gamma)`` for the
learners' discount 0.99: on the paper's disturbed program every policy (LS, OS)
is stopped at about 34 s, and the uncapped term (2 x 1400 decisions left) was
a one-step reward of -2800, several times the whole force term, that no policy
could avoid (``experiments/rl_reward_ablation.py``; docs/rl.md).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from vicbench.errors import ConfigError
from vicbench.validation import check_range

__all__ = ["QPReward", "RLRewardWeights"]


@dataclass(frozen=True)
class RLRewardWeights:
    """Weights of the RL reward (module docstring).

    Attributes:
        force_scale: F_s, N (> 0).
        tank_penalty: per decision ending with ``T < eps``.
        stop_penalty: per decision cut off by a safety stop.
        stop_horizon: at most this many cut-off decisions are charged (None: all).
    """

    force_scale: float = 10.0
    tank_penalty: float = 1.0
    stop_penalty: float = 2.0
    stop_horizon: int | None = None

    def __post_init__(self) -> None:
        check_range("RLRewardWeights.force_scale", self.force_scale, 1e-6, 1e6, low_inclusive=False)
        check_range("RLRewardWeights.tank_penalty", self.tank_penalty, 0.0, 1e6)
        check_range("RLRewardWeights.stop_penalty", self.stop_penalty, 0.0, 1e6)
        h = self.stop_horizon
        if h is not None and (isinstance(h, bool) or not isinstance(h, int) or not 1 <= h <= 10**9):
            raise ConfigError(f"RLRewardWeights.stop_horizon: expected an integer in [1, 1e9] or None, got {h!r}")

    def to_dict(self) -> dict[str, float]:
        """The weights as a JSON-ready mapping."""
        return dataclasses.asdict(self)


class QPReward(gym.Wrapper):
    """Replaces the env's reward by the QP-aligned reward; the terms are in ``info["rl_reward_terms"]``.

    Wraps a table-cleaning environment whose ``reward.force_scale`` is ``weights.force_scale``
    (:func:`vicbench.rl.make_rl_env` sets it); the force term is the decision's mean squared scaled force
    error, :attr:`vicbench.envs.reward.DecisionTerms.force_error` of ``env.unwrapped.last_decision``.
    """

    def __init__(self, env: gym.Env, weights: RLRewardWeights | None = None) -> None:
        super().__init__(env)
        self.weights = weights or RLRewardWeights()
        base = env.unwrapped
        p = base.params
        qp = p.qp
        self._k_min = np.array(qp.k_min, dtype=np.float64)
        self._r_over_q = np.array(qp.R, dtype=np.float64) / np.array(qp.Q, dtype=np.float64)
        self._eps = qp.eps
        traj_end = base.reference.trajectory.t_end + p.end_hold
        self._duration = traj_end if p.max_episode_seconds is None else min(traj_end, p.max_episode_seconds)
        self._control_dt = base.control_dt

    def step(self, action: np.ndarray) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, _, terminated, truncated, info = self.env.step(action)
        w = self.weights
        k = np.asarray(obs["stiffness_prev"], dtype=np.float64)
        terms = self.env.unwrapped.last_decision
        force = 0.0 if terms is None else terms.force_error
        stiff = float(np.sum(self._r_over_q * np.square((k - self._k_min) / w.force_scale)))
        tank = w.tank_penalty if float(obs["tank_energy"][0]) < self._eps else 0.0
        stop = 0.0
        if info.get("safety_stop", False):
            left = max(0.0, self._duration - float(obs["time"][0]))
            cut = math.ceil(left / self._control_dt - 1e-9)
            stop = w.stop_penalty * (cut if w.stop_horizon is None else min(cut, w.stop_horizon))
        reward = -(force + stiff) - tank - stop
        info["rl_reward_terms"] = {"force": -force, "stiffness": -stiff, "tank": -tank, "stop": -stop}
        return obs, float(reward), terminated, truncated, info
