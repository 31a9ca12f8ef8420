"""Reinforcement-learning comparator: the table-cleaning task for stable-baselines3, and its policy.

* :func:`make_rl_env` wraps an environment for RL: the Dict observation
  flattened and standardised with fixed, documented scales, the stiffness
  action rescaled to [-1, 1], a policy decision every ``decision_every`` ticks.
* :class:`SB3Policy` (built-in name ``"SB3"``) runs a trained model inside the
  benchmark like any other stiffness policy.

stable-baselines3 is the optional extra ``rl`` (``pip install "vicbench[rl]"``).
"""

from __future__ import annotations

from vicbench.rl.policy import SB3Policy
from vicbench.rl.wrappers import OBS_SCALES, RLObservation, make_rl_env, rl_observation_vector

__all__ = ["OBS_SCALES", "RLObservation", "SB3Policy", "make_rl_env", "rl_observation_vector"]
