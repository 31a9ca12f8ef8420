"""What a policy may read from an environment: QP/tank parameters, decision period, action bounds, start state."""

from __future__ import annotations

from typing import Any

import numpy as np

from vicbench.errors import ConfigError
from vicbench.optimize import StiffnessQPParams

__all__ = ["action_bounds", "control_dt", "qp_params", "start_configuration"]


def qp_params(env: Any) -> StiffnessQPParams:
    """``env.unwrapped.params.qp``: the stiffness QP / tank parameters the environment runs with."""
    params = getattr(getattr(env, "unwrapped", env), "params", None)
    qp = getattr(params, "qp", None)
    if not isinstance(qp, StiffnessQPParams):
        raise ConfigError(
            f"env: expected env.unwrapped.params.qp to be a StiffnessQPParams, got {type(qp).__name__} "
            f"(environment {type(getattr(env, 'unwrapped', env)).__name__})"
        )
    return qp


def control_dt(env: Any) -> float:
    """``env.unwrapped.control_dt``: time between two policy decisions [s], > 0."""
    dt = getattr(getattr(env, "unwrapped", env), "control_dt", None)
    try:
        value = float(dt)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ConfigError(f"env: expected env.unwrapped.control_dt to be a number of seconds, got {dt!r}") from None
    if not value > 0.0 or not np.isfinite(value):
        raise ConfigError(f"env: control_dt must be finite and > 0, got {value}")
    return value


def action_bounds(env: Any) -> tuple[np.ndarray, np.ndarray]:
    """``(low, high)`` of the environment's Box action space, as fresh float64 arrays."""
    space = getattr(env, "action_space", None)
    low, high = getattr(space, "low", None), getattr(space, "high", None)
    if low is None or high is None:
        raise ConfigError(f"env: expected a Box action space with low/high, got {space!r}")
    return np.array(low, dtype=np.float64), np.array(high, dtype=np.float64)


def start_configuration(env: Any) -> np.ndarray | None:
    """``env.unwrapped.start_configuration``: the arm's joint angles (7,) at every reset, a fresh float64 array;
    None if the environment does not expose one (it has no robot model a policy could use)."""
    start = getattr(getattr(env, "unwrapped", env), "start_configuration", None)
    if start is None:
        return None
    q = np.array(start, dtype=np.float64).reshape(-1)
    if q.shape != (7,) or not np.isfinite(q).all():
        raise ConfigError(f"env: expected start_configuration to be 7 finite joint angles, got {start!r}")
    return q
