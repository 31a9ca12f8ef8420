"""Reinforcement-learning comparator: the table-cleaning task for stable-baselines3, and its policy.

* :func:`make_rl_env` wraps an environment for RL: the Dict observation
  flattened and standardised with fixed, documented scales, the stiffness
  action rescaled to [-1, 1], a policy decision every ``decision_every`` ticks.
* :class:`SB3Policy` (built-in name ``"SB3"``) runs a trained model inside the
  benchmark like any other stiffness policy; :class:`TrainedPolicy` (``"RL"``)
  a ``vicbench train`` model with its saved config (default: the shipped one).
* :mod:`vicbench.rl.reward`: the QP-aligned reward; :mod:`vicbench.rl.train`:
  ``vicbench train`` (vectorised, evaluated, checkpointed, resumable).

stable-baselines3 is the optional extra ``rl`` (``pip install "vicbench[rl]"``).
"""

from __future__ import annotations

from vicbench.rl.config import TrainConfig
from vicbench.rl.policy import SB3Policy, TrainedPolicy, TrainedResidualPolicy, shipped_model_path
from vicbench.rl.reward import QPReward, RLRewardWeights
from vicbench.rl.wrappers import OBS_SCALES, RL_CONDITIONS, RLObservation, make_rl_env, rl_observation_vector

__all__ = [
    "OBS_SCALES",
    "RL_CONDITIONS",
    "QPReward",
    "RLObservation",
    "RLRewardWeights",
    "SB3Policy",
    "TrainConfig",
    "TrainedPolicy",
    "TrainedResidualPolicy",
    "make_rl_env",
    "rl_observation_vector",
    "shipped_model_path",
]
