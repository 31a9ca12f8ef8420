"""Episode metrics: what the benchmark reports for one :class:`~vicbench.episode_record.EpisodeRecord`.

Usage::

    from vicbench.metrics import compute_metrics, METRICS

    values = compute_metrics(env.unwrapped.episode_record())
    print(values["force_rmse_z"], values["wiped_fraction"])

:data:`METRICS` lists every metric with unit and definition
(:func:`metrics_markdown` renders it for docs/environments.md). Contents:

* :mod:`~vicbench.metrics.table` - the declared metric table.
* :mod:`~vicbench.metrics.compute` - :func:`compute_metrics`.
* :mod:`~vicbench.metrics.terms` - tracking errors, force peaks and limits, contact losses, tank and
  exchanged energy, success thresholds.
* :mod:`~vicbench.metrics.coverage` - wiped area on a raster grid.
* :mod:`~vicbench.metrics.stick_slip` - stick-slip intensity and stick events.
* :mod:`~vicbench.metrics.windows` - metrics per disturbance window.
* :mod:`~vicbench.metrics.sampling` - tick spacing, phase masks, runs.
"""

from __future__ import annotations

from vicbench.metrics.compute import compute_metrics
from vicbench.metrics.coverage import DEFAULT_GRID_M, wiped_fraction
from vicbench.metrics.sampling import CONTRACT_TICK_S, contact_mask, free_mask, runs, tick_durations, tick_period
from vicbench.metrics.stick_slip import (
    HIGHPASS_WINDOW_S,
    SLIDING_SPEED_MIN,
    SLIP_RATIO,
    STICK_RATIO,
    sliding_mask,
    stick_events,
    stick_slip_intensity,
)
from vicbench.metrics.table import METRICS, MetricKind, MetricSpec, MetricValue, metric_names, metrics_markdown
from vicbench.metrics.terms import (
    CONTACT_LOSS_MIN_S,
    SUCCESS_FORCE_BAND,
    SUCCESS_STROKE_SHARE,
    contact_losses,
    exchanged_energy,
    force_errors_z,
    peak_abs,
    position_rmse,
    stroke_force_rmse,
    tangential_rmse,
    tank_summary,
)
from vicbench.metrics.windows import WINDOW_METRICS, window_metrics

__all__ = [
    "CONTACT_LOSS_MIN_S",
    "CONTRACT_TICK_S",
    "DEFAULT_GRID_M",
    "HIGHPASS_WINDOW_S",
    "METRICS",
    "SLIDING_SPEED_MIN",
    "SLIP_RATIO",
    "STICK_RATIO",
    "SUCCESS_FORCE_BAND",
    "SUCCESS_STROKE_SHARE",
    "WINDOW_METRICS",
    "MetricKind",
    "MetricSpec",
    "MetricValue",
    "compute_metrics",
    "contact_losses",
    "contact_mask",
    "exchanged_energy",
    "force_errors_z",
    "free_mask",
    "metric_names",
    "metrics_markdown",
    "peak_abs",
    "position_rmse",
    "runs",
    "sliding_mask",
    "stick_events",
    "stick_slip_intensity",
    "stroke_force_rmse",
    "tangential_rmse",
    "tank_summary",
    "tick_durations",
    "tick_period",
    "window_metrics",
    "wiped_fraction",
]
