"""A trained stable-baselines3 model as a vicbench stiffness policy (built-in name ``"SB3"``)."""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

import numpy as np

from vicbench.errors import ConfigError
from vicbench.policies.env_access import action_bounds
from vicbench.policies.protocol import Observation, StiffnessPolicyBase
from vicbench.rl.wrappers import rl_observation_vector

ALGORITHMS = ("PPO", "SAC", "TD3", "A2C", "DDPG")


class SB3Policy(StiffnessPolicyBase):
    """Runs ``model.predict`` on the scaled observation and maps the action to stiffness.

    Args:
        env: the environment (its action bounds define the mapping from [-1, 1]).
        path: the model file saved by stable-baselines3 (``model.save(path)``).
        algo: the algorithm class that saved it, one of :data:`ALGORITHMS`.
        deterministic: use the mean action (no exploration noise).

    The model must have been trained on :func:`vicbench.rl.make_rl_env` (same
    observation scaling). Run it with the ``decision_every`` it was trained at.
    """

    name = "SB3"

    def __init__(self, env: Any, path: str | Path, algo: str = "PPO", deterministic: bool = True) -> None:
        if algo not in ALGORITHMS:
            raise ConfigError(f"algo: expected one of {ALGORITHMS}, got {algo!r}")
        try:
            sb3 = importlib.import_module("stable_baselines3")
        except ImportError as exc:
            raise ConfigError('SB3 policy: stable-baselines3 is not installed: pip install "vicbench[rl]"') from exc
        p = Path(path)
        if not p.is_file() and not p.with_suffix(".zip").is_file():
            raise ConfigError(f"path: no stable-baselines3 model at {p}")
        self.model = getattr(sb3, algo).load(str(p), device="cpu")
        self.deterministic = bool(deterministic)
        self._low, self._high = action_bounds(env)

    def act(self, obs: Observation) -> np.ndarray:
        action, _ = self.model.predict(rl_observation_vector(obs), deterministic=self.deterministic)
        a = np.clip(np.asarray(action, dtype=np.float64).reshape(3), -1.0, 1.0)
        return self._low + 0.5 * (a + 1.0) * (self._high - self._low)
