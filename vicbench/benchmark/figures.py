"""Figures of a run, rendered off-screen (Agg) to PNG bytes.

* :func:`episode_figure` - one episode in the layout of the paper's Fig. 5/6:
  desired vs measured force per axis, desired vs actual position per axis,
  stiffness per axis, tank energy with its floor; disturbance windows shaded,
  a safety stop marked.
* :func:`summary_figure` - bar chart of key metrics, policies x conditions,
  error bars = sample std over seeds.

No pyplot: figures are built on :class:`matplotlib.figure.Figure` with the Agg
canvas, so nothing global (backend, open figures) is touched.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from vicbench.episode_record import EpisodeRecord

__all__ = ["MAX_PLOT_POINTS", "SUMMARY_FIGURE_METRICS", "episode_figure", "summary_figure"]

MAX_PLOT_POINTS: int = 4000
"""Ticks are decimated to at most this many points per curve."""

SUMMARY_FIGURE_METRICS: tuple[tuple[str, str], ...] = (
    ("force_rmse_z", "force RMSE z [N]"),
    ("pos_rmse", "position RMSE [m]"),
    ("peak_force", "peak force [N]"),
    ("wiped_fraction", "wiped fraction"),
    ("completed_fraction", "completed fraction"),
    ("tank_min", "tank min [J]"),
)
"""``(metric, axis label)`` panels of :func:`summary_figure`."""

_AXES = ("x", "y", "z")


def _png(fig: Figure) -> bytes:
    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


def episode_figure(record: EpisodeRecord, title: str = "") -> bytes:
    """PNG bytes of one episode in the layout of the paper's Fig. 5/6."""
    n = record.steps
    step = max(1, math.ceil(n / MAX_PLOT_POINTS))
    idx = np.arange(0, n, step)
    t = record.t[idx]
    fig = Figure(figsize=(13, 10))
    # Fixed margins: constrained layout would double the rendering time.
    grid = fig.add_gridspec(4, 3, left=0.07, right=0.98, bottom=0.06, top=0.94, hspace=0.32, wspace=0.28)
    axes = []
    for j, a in enumerate(_AXES):
        ax = fig.add_subplot(grid[0, j])
        ax.plot(t, record.ref_force[idx, j], "k--", lw=1, label="$F^d$")
        ax.plot(t, record.force_true[idx, j], "C0", lw=0.9, label="F (true)")
        ax.plot(t, record.force_est[idx, j], "C1", lw=0.7, alpha=0.7, label=r"$\hat F^{ext}$")
        ax.axhline(record.force_max[j], color="r", lw=0.6, ls=":")
        ax.axhline(-record.force_max[j], color="r", lw=0.6, ls=":")
        ax.set_ylabel(f"F{a} [N]")
        axes.append(ax)
        ax = fig.add_subplot(grid[1, j])
        ax.plot(t, record.ref_pos[idx, j], "k--", lw=1, label="$x^d$")
        ax.plot(t, record.pos[idx, j], "C0", lw=0.9, label="x")
        ax.set_ylabel(f"{a} [m]")
        axes.append(ax)
        ax = fig.add_subplot(grid[2, j])
        ax.plot(t, record.stiffness[idx, j], "C2", lw=0.9)
        ax.set_ylabel(f"k{a} [N/m]")
        axes.append(ax)
    ax = fig.add_subplot(grid[3, :])
    ax.plot(t, record.tank_energy[idx], "C3", lw=0.9, label="T")
    ax.axhline(record.tank_eps, color="k", lw=0.8, ls="--", label=r"$\varepsilon$")
    ax.set_ylabel("tank [J]")
    ax.set_xlabel("t [s]")
    axes.append(ax)
    for ax in axes:
        for w in record.disturbance_windows:
            t0, t1 = w.get("t0"), w.get("t1")
            if t0 is not None and t1 is not None:
                ax.axvspan(float(t0), float(t1), color="0.6", alpha=0.25, lw=0)
        if record.safety_stop and math.isfinite(record.stop_time):
            ax.axvline(record.stop_time, color="r", lw=1.0)
        if n > 1:
            ax.set_xlim(float(record.t[0]), float(record.t[-1]))  # windows after a stop do not stretch the axis
        ax.grid(True, lw=0.3)
    axes[0].legend(fontsize=7, loc="upper right")
    axes[1].legend(fontsize=7, loc="upper right")
    axes[-1].legend(fontsize=7, loc="upper right")
    stop = f" - safety stop at {record.stop_time:.2f} s ({record.stop_reason})" if record.safety_stop else ""
    fig.suptitle(f"{title}{stop}")
    return _png(fig)


def summary_figure(
    summary: pd.DataFrame,
    *,
    policies: Sequence[str] | None = None,
    conditions: Sequence[str] | None = None,
    title: str = "",
) -> bytes:
    """PNG bytes of grouped bars (x: policy, colour: condition) for :data:`SUMMARY_FIGURE_METRICS`."""
    pols = list(policies) if policies is not None else list(dict.fromkeys(summary["policy"]))
    conds = list(conditions) if conditions is not None else list(dict.fromkeys(summary["condition"]))
    fig = Figure(figsize=(13, 7))
    axes = fig.subplots(
        2, 3, gridspec_kw={"left": 0.05, "right": 0.98, "bottom": 0.06, "top": 0.9, "hspace": 0.3}
    ).ravel()
    width = 0.8 / max(1, len(conds))
    x = np.arange(len(pols))
    for ax, (metric, label) in zip(axes, SUMMARY_FIGURE_METRICS, strict=False):
        for ci, c in enumerate(conds):
            means, stds = [], []
            for p in pols:
                r = summary[(summary["policy"] == p) & (summary["condition"] == c)]
                means.append(float(r[f"{metric}_mean"].iloc[0]) if len(r) else math.nan)
                stds.append(float(r[f"{metric}_std"].iloc[0]) if len(r) else math.nan)
            err = np.nan_to_num(np.array(stds), nan=0.0)
            ax.bar(x + (ci - (len(conds) - 1) / 2) * width, means, width, yerr=err, capsize=3, label=c)
        ax.set_xticks(x, pols)
        ax.set_title(label, fontsize=10)
        ax.grid(True, axis="y", lw=0.3)
    axes[0].legend(fontsize=8)
    if title:
        fig.suptitle(title)
    return _png(fig)
