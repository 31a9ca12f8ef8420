"""Constant stiffness: the paper's baselines LS (``k = k_min``) and HS (``k = k_max``), and any fixed ``k``."""

from __future__ import annotations

from typing import Any

import numpy as np

from vicbench.errors import ConfigError
from vicbench.policies.env_access import action_bounds, qp_params
from vicbench.policies.protocol import Observation, StiffnessPolicyBase
from vicbench.validation import as_vector

__all__ = ["ConstantStiffness", "HighStiffness", "LowStiffness"]


class ConstantStiffness(StiffnessPolicyBase):
    """The same stiffness at every decision.

    Args:
        env: the environment (its action bounds validate ``k``).
        k: stiffness [N/m], a scalar (all axes) or 3 values, within the action bounds.
    """

    name = "constant"

    def __init__(self, env: Any, k: Any) -> None:
        low, high = action_bounds(env)
        kk = as_vector("k", k, low.shape[0])
        if np.any(kk < low) or np.any(kk > high):
            raise ConfigError(f"k: {kk.tolist()} N/m is outside the action bounds [{low.tolist()}, {high.tolist()}]")
        self._k = kk
        self._k.flags.writeable = False

    @property
    def k(self) -> np.ndarray:
        """The stiffness returned at every decision [N/m] (read-only)."""
        return self._k

    def act(self, obs: Observation) -> np.ndarray:
        """``k`` (a fresh copy)."""
        return self._k.copy()


class LowStiffness(ConstantStiffness):
    """LS: ``k = k_min`` of ``env.unwrapped.params.qp`` (paper: 200 N/m per axis). Takes no parameters."""

    name = "LS"

    def __init__(self, env: Any) -> None:
        super().__init__(env, qp_params(env).k_min)


class HighStiffness(ConstantStiffness):
    """HS: ``k = k_max`` of ``env.unwrapped.params.qp`` (paper: 1000 N/m per axis). Takes no parameters."""

    name = "HS"

    def __init__(self, env: Any) -> None:
        super().__init__(env, qp_params(env).k_max)
