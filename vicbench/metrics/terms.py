"""Per-episode reductions of the recorded signals: tracking errors, force peaks and limits, contact
losses, tank and exchanged energy, and the episode's success.

All functions take plain arrays and tick masks and return NaN when a mask selects no tick (a metric
over an empty set is undefined, not zero).
"""

from __future__ import annotations

import numpy as np

from vicbench.metrics.sampling import runs

__all__ = [
    "CONTACT_LOSS_MIN_S",
    "SUCCESS_FORCE_BAND",
    "SUCCESS_STROKE_SHARE",
    "contact_losses",
    "exchanged_energy",
    "foam_law_gap",
    "force_errors_z",
    "peak_abs",
    "position_rmse",
    "stroke_force_rmse",
    "tangential_rmse",
    "tank_summary",
]

CONTACT_LOSS_MIN_S: float = 0.005
"""A contact loss is the pad off the table for at least this long (s) while a stroke is wiping."""

SUCCESS_FORCE_BAND: float = 5.0
"""A stroke tracks the force when its RMSE of ``F_z - F^d_z`` is at most this (N; ~28 % of the taught 18 N)."""

SUCCESS_STROKE_SHARE: float = 0.8
"""An episode succeeds when at least this share of its strokes track the force (5 of the paper's 6)."""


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


def tangential_rmse(pos: np.ndarray, ref_pos: np.ndarray, mask: np.ndarray) -> float:
    """``sqrt(mean ||(x - x_d)_{xy}||^2)`` [m]: the in-plane tracking error over ``mask``; NaN if empty."""
    diff = pos[mask, :2] - ref_pos[mask, :2]
    if diff.shape[0] == 0:
        return float("nan")
    return float(np.sqrt(np.mean(np.sum(diff * diff, axis=1))))


def peak_abs(values: np.ndarray) -> float:
    """Largest absolute entry of ``values``; NaN if empty."""
    if values.size == 0:
        return float("nan")
    return float(np.max(np.abs(values)))


def contact_losses(in_contact: np.ndarray, pressing: np.ndarray, phase: np.ndarray, dt: float) -> int:
    """Times the pad leaves the table for >= :data:`CONTACT_LOSS_MIN_S` while a stroke is wiping.

    Counted per stroke (``phase`` even, >= 0) between its first and its last ``pressing`` tick (in contact
    with at least the wiping force), so touch-down and the light flicker of a lift-off are not losses.
    """
    min_ticks = max(1, round(CONTACT_LOSS_MIN_S / dt))
    count = 0
    stroke = (phase >= 0) & (phase % 2 == 0)
    for a, b in runs(stroke):
        wiping = np.flatnonzero(pressing[a:b])
        if wiping.size == 0:
            continue
        inside = ~in_contact[a + wiping[0] : a + wiping[-1] + 1]
        count += sum(1 for s, e in runs(inside) if e - s >= min_ticks)
    return count


def stroke_force_rmse(force_z: np.ndarray, ref_force_z: np.ndarray, phase: np.ndarray) -> np.ndarray:
    """RMSE of ``F_z - F^d_z`` [N] over each stroke's ticks (``phase`` 0, 2, 4, ...), in stroke order."""
    out = []
    for p in np.unique(phase[(phase >= 0) & (phase % 2 == 0)]):
        err = force_z[phase == p] - ref_force_z[phase == p]
        out.append(float(np.sqrt(np.mean(err * err))))
    return np.array(out)


def tank_summary(energy: np.ndarray, eps: float) -> tuple[float, float, int]:
    """``(min, final, ticks below eps)`` of a tank energy trajectory [J]; NaNs and 0 if empty."""
    if energy.size == 0:
        return float("nan"), float("nan"), 0
    return float(np.min(energy)), float(energy[-1]), int(np.count_nonzero(energy < eps))


def exchanged_energy(force: np.ndarray, vel: np.ndarray, durations: np.ndarray) -> float:
    """``sum_i F_i . v_i Δt_i`` [J]: work of the environment's force on the end-effector."""
    return float(np.sum(np.einsum("ij,ij->i", force, vel) * durations))


def foam_law_gap(force_z: np.ndarray, foam_force: np.ndarray, in_contact: np.ndarray, pad_limit: np.ndarray) -> float:
    """``max |force_z - foam_force|`` [N] over the ticks in contact where no limit of the pad carried force (NaN if
    there are none)."""
    mask = np.asarray(in_contact, dtype=bool) & ~np.asarray(pad_limit, dtype=bool)
    if not mask.any():
        return float("nan")
    return float(np.max(np.abs(force_z[mask] - foam_force[mask])))
