"""Energy terms: the tank's trajectory and the work exchanged with the environment."""

from __future__ import annotations

import numpy as np

__all__ = ["exchanged_energy", "tank_summary"]


def tank_summary(energy: np.ndarray, eps: float) -> tuple[float, float, int]:
    """``(min, final, ticks below eps)`` of a tank energy trajectory [J]; NaNs and 0 if empty."""
    if energy.size == 0:
        return float("nan"), float("nan"), 0
    return float(np.min(energy)), float(energy[-1]), int(np.count_nonzero(energy < eps))


def exchanged_energy(force: np.ndarray, vel: np.ndarray, durations: np.ndarray) -> float:
    """``sum_i F_i . v_i Δt_i`` [J]: work of the environment's force on the end-effector."""
    return float(np.sum(np.einsum("ij,ij->i", force, vel) * durations))
