"""The table-cleaning task for dm_control users: a ``dm_env.Environment`` over the Gymnasium env.

Specs come from the Gymnasium spaces (``Box`` -> ``BoundedArray`` or ``Array``,
``Dict`` -> dict of specs). A terminal step (task finished or safety stop) has
discount 0; a truncation (``max_episode_seconds``) ends the episode with
discount 1, as dm_env prescribes for time limits. After a LAST step the next
``step`` call starts a new episode, per the dm_env contract.
"""

from __future__ import annotations

from typing import Any

import dm_env
import gymnasium as gym
import numpy as np
from dm_env import specs
from gymnasium import spaces

import vicbench
from vicbench.errors import ConfigError


def _spec(space: spaces.Space, name: str) -> Any:
    if isinstance(space, spaces.Dict):
        return {k: _spec(s, k) for k, s in space.spaces.items()}
    if isinstance(space, spaces.Box):
        if np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high)):
            return specs.BoundedArray(space.shape, space.dtype, space.low, space.high, name=name)
        return specs.Array(space.shape, space.dtype, name=name)
    raise ConfigError(f"{name}: space {type(space).__name__} has no dm_env spec mapping")


class DmEnvAdapter(dm_env.Environment):
    """Wraps a vicbench Gymnasium env; ``seed`` seeds the first reset, later resets continue the stream."""

    def __init__(self, env: gym.Env, seed: int | None = None) -> None:
        self._env = env
        self._seed = seed
        self._observation_spec = _spec(env.observation_space, "observation")
        self._action_spec = _spec(env.action_space, "action")
        self._reset_next = True

    @property
    def gym_env(self) -> gym.Env:
        return self._env

    def reset(self) -> dm_env.TimeStep:
        obs, _ = self._env.reset(seed=self._seed)
        self._seed = None
        self._reset_next = False
        return dm_env.restart(obs)

    def step(self, action: np.ndarray) -> dm_env.TimeStep:
        if self._reset_next:
            return self.reset()
        obs, reward, terminated, truncated, _ = self._env.step(action)
        if terminated:
            self._reset_next = True
            return dm_env.termination(reward, obs)
        if truncated:
            self._reset_next = True
            return dm_env.truncation(reward, obs)
        return dm_env.transition(reward, obs)

    def observation_spec(self) -> Any:
        return self._observation_spec

    def action_spec(self) -> Any:
        return self._action_spec

    def reward_spec(self) -> specs.Array:
        return specs.Array((), np.float64, name="reward")

    def close(self) -> None:
        self._env.close()


def make_dm_env(condition: str = "nominal", seed: int | None = None, **kwargs: Any) -> DmEnvAdapter:
    """``make_dm_env("disturbed", seed=0, max_episode_seconds=5.0)``: the task as a dm_env."""
    if condition not in vicbench.ENV_IDS:
        raise ConfigError(f"condition: expected one of {sorted(vicbench.ENV_IDS)}, got {condition!r}")
    return DmEnvAdapter(gym.make(vicbench.ENV_IDS[condition], **kwargs).unwrapped, seed)
