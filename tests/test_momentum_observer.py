"""The momentum observer's gain is bounded by its measured discrete stability limit (K_O dt < 2)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from vicbench.control.momentum_observer import MomentumObserver
from vicbench.envs.params import TableCleaningParams, resolve_params
from vicbench.errors import ConfigError

ENV_ID = "vicbench/TableCleaning-v0"


def _observer_diverges(observer: MomentumObserver, q: np.ndarray, steps: int = 3000) -> bool:
    """Hold the robot still with zero torque: the residual must settle on gravity; does it blow up instead?"""
    qd = np.zeros_like(q)
    observer.reset(q, qd)
    for _ in range(steps):
        observer.update(q, qd, np.zeros(7), 1e-3)
        if not np.all(np.abs(observer.residual) < 1e8):
            return True
    return False


def test_observer_gain_is_bounded_by_the_measured_discrete_stability_limit() -> None:
    env = gym.make(ENV_ID, max_episode_seconds=0.03)
    base = env.unwrapped
    model, q = base.loop.controller.terms.model, base.loop.plant.q.copy()
    # Measure where the real observer diverges (bisection on the gain, 1 kHz).
    lo, hi = 1000.0, 4000.0
    assert not _observer_diverges(MomentumObserver(model, lo), q)
    assert _observer_diverges(MomentumObserver(model, hi), q)
    while hi - lo > 2.0:
        mid = 0.5 * (lo + hi)
        if _observer_diverges(MomentumObserver(model, mid), q):
            hi = mid
        else:
            lo = mid
    measured = 0.5 * (lo + hi)
    assert measured == pytest.approx(2.0 / 1e-3, rel=0.01), measured  # K_O dt < 2, as derived
    # The config accepts just below it and refuses at it, saying why.
    TableCleaningParams(observer_gain=1999.0)
    with pytest.raises(ConfigError, match=r"observer_gain: 2000.0 is outside .*stable only for K_O dt < 2"):
        TableCleaningParams(observer_gain=2000.0)
    with pytest.raises(ConfigError, match=r"observer_gain < 2 / scene.timestep = 2000 at scene.timestep = 0.001"):
        resolve_params({"observer_gain": 5000.0})
