"""The task as an RL problem: flat, scaled observations and a normalised stiffness action.

The observation vector is the env's Dict in a fixed key order, each entry
divided by a fixed scale (:data:`OBS_SCALES`: metres by 0.1, forces by 20 N,
stiffness by 1000 N/m, ...), so the same trained network sees the same
numbers in training and in the benchmark. The action a in [-1, 1]^3 maps to
k = k_min + (a + 1) / 2 (k_max - k_min): the learner's action is normalised,
the environment keeps N/m.

Residual runs (``residual="OS"``): a base policy proposes ``k_base`` from the
same Dict observation; the action is an offset, ``k = clip(k_base + s a, k_min,
k_max)`` with ``s = residual_scale`` N/m, so ``a = 0`` is the base policy
exactly; the vector gets ``k_base / 1000`` appended (:func:`residual_vector`),
so the learner sees what it corrects.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

import vicbench
from vicbench.envs.interface import rl_scales
from vicbench.errors import ConfigError
from vicbench.rl.reward import QPReward, RLRewardWeights

OBS_SCALES: dict[str, float] = rl_scales()
"""Scale of each observation entry (SI units); the vector holds value / scale (declared in
:data:`vicbench.envs.interface.OBSERVATION`)."""


def rl_observation_vector(obs: dict[str, np.ndarray]) -> np.ndarray:
    """The flat, scaled float32 vector of a Dict observation."""
    return np.concatenate([np.asarray(obs[k], dtype=np.float64) / s for k, s in OBS_SCALES.items()]).astype(np.float32)


RESIDUAL_SCALE: float = 1000.0
"""N/m: a residual run's vector holds the base policy's stiffness divided by this (as ``stiffness_prev``)."""


def residual_vector(obs: dict[str, np.ndarray], k_base: np.ndarray) -> np.ndarray:
    """A residual run's vector: :func:`rl_observation_vector` followed by ``k_base / RESIDUAL_SCALE``."""
    extra = np.asarray(k_base, dtype=np.float64).reshape(3) / RESIDUAL_SCALE
    return np.concatenate([rl_observation_vector(obs), extra.astype(np.float32)])


def residual_stiffness(k_base: np.ndarray, action: np.ndarray, scale: float, low: Any, high: Any) -> np.ndarray:
    """``clip(k_base + scale * clip(action, -1, 1), low, high)`` [N/m]."""
    a = np.clip(np.asarray(action, dtype=np.float64).reshape(3), -1.0, 1.0)
    return np.clip(np.asarray(k_base, dtype=np.float64).reshape(3) + scale * a, low, high)


class RLObservation(gym.Wrapper):
    """Flat scaled observations and actions in [-1, 1]^3 over a vicbench environment.

    Args:
        env: the (reward-wrapped) vicbench environment.
        residual: ``None``, or the name of the base policy of a residual run (``"OS"``), built on ``env``.
        residual_scale: N/m of offset at ``|a| = 1``.
    """

    def __init__(self, env: gym.Env, residual: str | None = None, residual_scale: float = 400.0) -> None:
        super().__init__(env)
        missing = set(OBS_SCALES) - set(env.observation_space.spaces)
        if missing:
            raise ConfigError(f"RLObservation: the environment lacks observation keys {sorted(missing)}")
        n = sum(int(np.prod(env.observation_space[k].shape)) for k in OBS_SCALES)
        self.base: Any = None
        self.residual_scale = float(residual_scale)
        if residual is not None:
            from vicbench.policies import make_policy

            self.base = make_policy(residual, env)
            n += 3
        self._k_base = np.zeros(3)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
        self._low = env.action_space.low.astype(np.float64)
        self._high = env.action_space.high.astype(np.float64)

    def stiffness(self, action: np.ndarray) -> np.ndarray:
        """k (N/m) for a normalised action (residual runs: offset from the last observation's base k)."""
        if self.base is not None:
            return residual_stiffness(self._k_base, action, self.residual_scale, self._low, self._high)
        a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        return self._low + 0.5 * (a + 1.0) * (self._high - self._low)

    def _vector(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        if self.base is None:
            return rl_observation_vector(obs)
        self._k_base = np.asarray(self.base.act(obs), dtype=np.float64).reshape(3)
        return residual_vector(obs, self._k_base)

    def reset(self, **kwargs: Any) -> tuple[np.ndarray, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        if self.base is not None:
            self.base.reset(seed=kwargs.get("seed"))
        return self._vector(obs), info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(self.stiffness(action))
        return self._vector(obs), reward, terminated, truncated, info


RL_CONDITIONS: dict[str, str] = dict(vicbench.ENV_IDS)
"""Conditions of the RL task: the benchmark's (``random`` draws a new disturbance program every episode)."""


def make_rl_env(
    condition: str = "nominal",
    decision_every: int = 20,
    reward: RLRewardWeights | None = None,
    residual: str | None = None,
    residual_scale: float = 400.0,
    **kwargs: Any,
) -> RLObservation:
    """The task for RL: ``decision_every`` ticks per decision (20 -> 50 Hz), flat scaled observations.

    The reward is :class:`~vicbench.rl.reward.QPReward` (the QP's terms) with
    ``reward`` weights; ``residual``/``residual_scale`` make it a residual task
    (module docstring); ``kwargs`` go to ``gym.make`` (``params`` may be a dict
    of dotted overrides; the env's force-term weights are set for the reward).
    """
    if condition not in RL_CONDITIONS:
        raise ConfigError(f"condition: expected one of {sorted(RL_CONDITIONS)}, got {condition!r}")
    weights = reward or RLRewardWeights()
    params = kwargs.pop("params", None)
    if params is not None and not isinstance(params, dict):
        raise ConfigError("params: make_rl_env takes a dict of (dotted) overrides")
    params = {**(params or {}), "reward.force": 1.0, "reward.force_scale": weights.force_scale}
    env = gym.make(RL_CONDITIONS[condition], decision_every=decision_every, params=params, **kwargs)
    return RLObservation(QPReward(env, weights), residual=residual, residual_scale=residual_scale)
