"""``compute_metrics``: every metric of :data:`~vicbench.metrics.table.METRICS` from one record."""

from __future__ import annotations

import math

import numpy as np

from vicbench.episode_record import EpisodeRecord
from vicbench.metrics.coverage import DEFAULT_GRID_M, wiped_fraction
from vicbench.metrics.sampling import contact_mask, free_mask, tick_durations, tick_period
from vicbench.metrics.stick_slip import sliding_mask, stick_events, stick_slip_intensity
from vicbench.metrics.table import METRICS, MetricValue
from vicbench.metrics.terms import (
    SUCCESS_FORCE_BAND,
    SUCCESS_STROKE_SHARE,
    contact_losses,
    exchanged_energy,
    foam_law_gap,
    force_errors_z,
    peak_abs,
    position_rmse,
    stroke_force_rmse,
    tangential_rmse,
    tank_summary,
)

__all__ = ["compute_metrics"]


def _completed(recorded: float, duration: float, dt: float) -> float:
    if not duration > 0.0:
        return float("nan")
    if recorded >= duration - 0.5 * dt:
        return 1.0
    return max(0.0, recorded / duration)


def _mean(values: np.ndarray) -> float:
    return float(np.mean(values)) if values.size else float("nan")


def compute_metrics(record: EpisodeRecord, *, grid: float = DEFAULT_GRID_M) -> dict[str, MetricValue]:
    """All episode metrics, keyed and ordered as :data:`~vicbench.metrics.table.METRICS`.

    Pure NumPy, no side effects. Undefined values (e.g. contact metrics of an
    episode that stopped before the first stroke) are NaN, never an exception.

    Args:
        record: the episode.
        grid: raster cell side of ``wiped_fraction`` [m].
    """
    n = record.steps
    dt = tick_period(record.t)
    durations = tick_durations(record.t)
    contact = contact_mask(record)
    free = free_mask(record)
    recorded = float(record.t[-1] - record.t[0] + dt) if n else 0.0
    rmse_z, mae_z, bias_z = force_errors_z(record.force_true, record.ref_force, contact)
    force_max = np.asarray(record.force_max, dtype=np.float64)
    tmin, tfinal, below = tank_summary(record.tank_energy, record.tank_eps)
    pressing = record.in_contact & (record.force_true[:, 2] >= record.wipe_force)
    sliding = sliding_mask(contact, record.in_contact, record.ref_vel[:, 0])
    stop_time = float(record.stop_time) if record.safety_stop else float("nan")
    over_limit = np.any(np.abs(record.force_true) > force_max, axis=1)
    completed = _completed(recorded, float(record.duration), dt)
    strokes = stroke_force_rmse(record.force_true[:, 2], record.ref_force[:, 2], record.phase)
    tracked = int(np.count_nonzero(strokes <= SUCCESS_FORCE_BAND))
    n_strokes = len(record.strokes)
    success = (
        completed == 1.0
        and not record.safety_stop
        and n_strokes > 0
        and tracked >= SUCCESS_STROKE_SHARE * n_strokes - 1e-9
    )
    values: dict[str, MetricValue] = {
        "steps": n,
        "duration": float(record.duration),
        "recorded_time": recorded,
        "completed_fraction": completed,
        "safety_stop": bool(record.safety_stop),
        "stop_time": stop_time if math.isfinite(stop_time) else float("nan"),
        "stop_reason": str(record.stop_reason),
        "force_rmse_z": rmse_z,
        "force_mae_z": mae_z,
        "force_bias_z": bias_z,
        "pos_rmse": position_rmse(record.pos, record.ref_pos),
        "pos_rmse_contact": position_rmse(record.pos, record.ref_pos, contact),
        "pos_rmse_free": position_rmse(record.pos, record.ref_pos, free),
        "tangential_rmse_contact": tangential_rmse(record.pos, record.ref_pos, contact & record.in_contact),
        "peak_force": peak_abs(record.force_true),
        "peak_force_z": peak_abs(record.force_true[:, 2]),
        "force_limit_steps": int(np.count_nonzero(over_limit)),
        "time_above_fmax": float(np.sum(durations[over_limit])),
        "contact_losses": contact_losses(record.in_contact, pressing, record.phase, dt),
        "strokes_tracked": tracked,
        "success": bool(success),
        "wiped_fraction": wiped_fraction(record.strokes, record.pad_size, record.pos[:, :2], pressing, grid=grid),
        "stick_slip_x": stick_slip_intensity(record.force_true[:, 0], sliding, dt),
        "stick_events_x": stick_events(record.vel[:, 0], record.ref_vel[:, 0], sliding),
        "tank_min": tmin,
        "tank_final": tfinal,
        "tank_below_eps_steps": below,
        "mean_k_x": _mean(record.stiffness[:, 0]),
        "mean_k_y": _mean(record.stiffness[:, 1]),
        "mean_k_z": _mean(record.stiffness[:, 2]),
        "energy_exchanged": exchanged_energy(record.force_true, record.vel, durations),
        "torque_saturation_steps": int(np.count_nonzero(record.torque_saturated)),
        "pad_limit_ticks": int(np.count_nonzero(record.pad_limit)),
        "foam_law_gap": foam_law_gap(record.force_true[:, 2], record.foam_force, record.in_contact, record.pad_limit),
    }
    return {m.name: values[m.name] for m in METRICS}
