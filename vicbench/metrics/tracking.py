"""Force and position tracking errors, and force peaks.

All functions take plain arrays and a tick mask and return NaN when the mask
selects no tick (a metric over an empty set is undefined, not zero).
"""

from __future__ import annotations

import numpy as np

__all__ = ["force_errors_z", "peak_abs", "position_rmse"]


def force_errors_z(force: np.ndarray, ref_force: np.ndarray, mask: np.ndarray) -> tuple[float, float, float]:
    """``(rmse, mae, bias)`` [N] of ``force[:, 2] - ref_force[:, 2]`` over the ticks in ``mask``."""
    err = force[mask, 2] - ref_force[mask, 2]
    if err.size == 0:
        nan = float("nan")
        return nan, nan, nan
    return float(np.sqrt(np.mean(err * err))), float(np.mean(np.abs(err))), float(np.mean(err))


def position_rmse(pos: np.ndarray, ref_pos: np.ndarray, mask: np.ndarray | None = None) -> float:
    """``sqrt(mean ||pos - ref_pos||^2)`` [m] over the ticks in ``mask`` (all if ``None``); NaN if none."""
    diff = pos - ref_pos if mask is None else pos[mask] - ref_pos[mask]
    if diff.shape[0] == 0:
        return float("nan")
    return float(np.sqrt(np.mean(np.sum(diff * diff, axis=1))))


def peak_abs(values: np.ndarray) -> float:
    """Largest absolute entry of ``values``; NaN if empty."""
    if values.size == 0:
        return float("nan")
    return float(np.max(np.abs(values)))
