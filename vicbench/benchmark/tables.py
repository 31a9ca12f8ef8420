"""Result tables: the episodes table, the per policy x condition summary and its markdown rendering."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
import pandas as pd

from vicbench.benchmark.schema import (
    EPISODE_COLUMNS,
    STAT_PREFIX,
    SUMMARY_ID_COLUMNS,
    WINDOW_COLUMNS,
    summary_metric_names,
    validate_episodes_table,
    validate_summary_table,
    validate_windows_table,
)
from vicbench.metrics import METRICS

__all__ = [
    "SUMMARY_MD_METRICS",
    "disturbance_matrix_markdown",
    "episodes_frame",
    "summary_frame",
    "summary_markdown",
    "windows_frame",
]

SUMMARY_MD_METRICS: tuple[str, ...] = (
    "success",
    "safety_stop",
    "force_rmse_z",
    "force_bias_z",
    "tangential_rmse_contact",
    "peak_force",
    "time_above_fmax",
    "contact_losses",
    "completed_fraction",
    "wiped_fraction",
    "stick_slip_x",
    "tank_min",
    "mean_k_x",
    "mean_k_z",
)
"""Metrics shown in ``summary.md`` (``summary.csv`` has all of them); booleans print as counts ``k/n``."""

_BOOL_METRICS = frozenset(m.name for m in METRICS if m.kind == "bool")


def episodes_frame(rows: Iterable[dict[str, Any]]) -> pd.DataFrame:
    """The validated episodes table of ``rows`` (declared columns first, then sorted ``stat_*``)."""
    rows = list(rows)
    stats = sorted({k for r in rows for k in r if k.startswith(STAT_PREFIX)})
    columns = [c.name for c in EPISODE_COLUMNS] + stats
    df = pd.DataFrame([{c: r.get(c) for c in columns} for r in rows], columns=columns)
    return validate_episodes_table(df)


def windows_frame(episodes: Iterable[tuple[dict[str, Any], Sequence[dict[str, Any]]]]) -> pd.DataFrame:
    """The validated windows table from ``(row, windows)`` pairs (rows that are not ok are skipped)."""
    out = []
    for row, windows in episodes:
        if row.get("status") != "ok":
            continue
        for i, w in enumerate(windows):
            values = {c.name: w.get(c.name) for c in WINDOW_COLUMNS}
            values.update(policy=row["policy"], condition=row["condition"], seed=row["seed"], window=i)
            out.append({k: (math.nan if v is None and k not in ("name",) else v) for k, v in values.items()})
    return validate_windows_table(pd.DataFrame(out, columns=[c.name for c in WINDOW_COLUMNS]))


def summary_frame(
    episodes: pd.DataFrame, *, policies: Sequence[str] | None = None, conditions: Sequence[str] | None = None
) -> pd.DataFrame:
    """Mean and sample std (ddof = 1) over the ok episodes of each policy x condition.

    Booleans average to rates. Groups are ordered by ``policies`` and
    ``conditions`` (default: order of first appearance).
    """
    pols = list(policies) if policies is not None else list(dict.fromkeys(episodes["policy"]))
    conds = list(conditions) if conditions is not None else list(dict.fromkeys(episodes["condition"]))
    metrics = list(summary_metric_names()) + sorted(c for c in episodes.columns if str(c).startswith(STAT_PREFIX))
    out = []
    for p in pols:
        for c in conds:
            g = episodes[(episodes["policy"] == p) & (episodes["condition"] == c)]
            if g.empty:
                continue
            ok = g[g["status"] == "ok"]
            row: dict[str, Any] = {
                "policy": p,
                "condition": c,
                "episodes": len(g),
                "ok": len(ok),
                "failed": len(g) - len(ok),
            }
            for m in metrics:
                vals = ok[m].astype("Float64").to_numpy(dtype=np.float64, na_value=np.nan)
                vals = vals[np.isfinite(vals)]
                row[f"{m}_mean"] = float(np.mean(vals)) if vals.size else math.nan
                row[f"{m}_std"] = float(np.std(vals, ddof=1)) if vals.size > 1 else math.nan
            out.append(row)
    columns = [c.name for c in SUMMARY_ID_COLUMNS] + [f"{m}_{s}" for m in metrics for s in ("mean", "std")]
    return validate_summary_table(pd.DataFrame(out, columns=columns))


def _count(mean: float, ok: int) -> str:
    """A boolean metric's mean over ``ok`` episodes as the count ``k/ok``."""
    if not math.isfinite(mean):
        return "–"
    return f"{round(mean * ok)}/{ok}"


def _fmt(mean: float, std: float) -> str:
    if not math.isfinite(mean):
        return "–"
    if not math.isfinite(std):
        return f"{mean:.4g}"
    return f"{mean:.4g} ± {std:.2g}"


def summary_markdown(
    summary: pd.DataFrame,
    *,
    title: str = "Benchmark summary",
    metrics: Sequence[str] = SUMMARY_MD_METRICS,
    episodes: pd.DataFrame | None = None,
) -> str:
    """Markdown: a table of ``mean ± std`` per policy x condition, and the failed episodes if any."""
    header = ["policy", "condition", "ok/n", *metrics]
    lines = [
        f"# {title}",
        "",
        "Mean ± sample std over seeds (episodes that ran: ok/n); success and safety stops as counts.",
        "",
    ]
    lines.append("| " + " | ".join(header) + " |")
    lines.append("|" + "|".join("---" for _ in header) + "|")
    for _, r in summary.iterrows():
        cells = [str(r["policy"]), str(r["condition"]), f"{int(r['ok'])}/{int(r['episodes'])}"]
        ok = int(r["ok"])
        for m in metrics:
            mean, std = float(r[f"{m}_mean"]), float(r[f"{m}_std"])
            cells.append(_count(mean, ok) if m in _BOOL_METRICS else _fmt(mean, std))
        lines.append("| " + " | ".join(cells) + " |")
    if episodes is not None:
        failed = episodes[episodes["status"] != "ok"]
        if not failed.empty:
            lines += [
                "",
                "## Failed episodes",
                "",
                "| policy | condition | seed | status | error |",
                "|---|---|---|---|---|",
            ]
            for _, r in failed.iterrows():
                err = str(r["error"]).replace("|", "\\|")
                lines.append(f"| {r['policy']} | {r['condition']} | {r['seed']} | {r['status']} | {err} |")
    return "\n".join(lines) + "\n"


def disturbance_matrix_markdown(
    episodes: pd.DataFrame, windows: pd.DataFrame, *, policies: Sequence[str] | None = None
) -> str:
    """Markdown matrix policy x disturbance (by window name) over the ok episodes that scheduled it.

    Each cell: safety stops inside the window (``t0 <= stop_time <= t1``) as ``k/n``, the mean peak true
    force and the mean F_z RMSE of the window's contact ticks (``windows.csv``'s ``peak_force``,
    ``force_rmse_z``; "–" if no episode reached the window). Empty string if there is no window.
    """
    if windows.empty:
        return ""
    ok = episodes[episodes["status"] == "ok"]
    stops = {
        (r["policy"], r["condition"], int(r["seed"])): float(r["stop_time"]) if bool(r["safety_stop"]) else math.nan
        for _, r in ok.iterrows()
    }
    names = list(dict.fromkeys(windows["name"]))
    pols = list(policies) if policies is not None else list(dict.fromkeys(windows["policy"]))
    lines = [
        "## Per disturbance",
        "",
        "Per policy and disturbance, over the episodes that scheduled it: safety stops inside its window "
        "(k/n), mean peak true |F| and mean F_z RMSE over the window's contact ticks.",
        "",
        "| policy | " + " | ".join(names) + " |",
        "|---|" + "|".join("---" for _ in names) + "|",
    ]
    for p in pols:
        cells = [p]
        for name in names:
            w = windows[(windows["policy"] == p) & (windows["name"] == name)]
            if w.empty:
                cells.append("–")
                continue
            n = len(w)
            k = 0
            for _, r in w.iterrows():
                stop = stops.get((r["policy"], r["condition"], int(r["seed"])), math.nan)
                k += int(math.isfinite(stop) and float(r["t0"]) <= stop <= float(r["t1"]))
            peak = w["peak_force"].astype(float)
            rmse = w["force_rmse_z"].astype(float)
            peak_s = f"{peak.mean():.1f} N" if peak.notna().any() else "–"
            rmse_s = f"{rmse.mean():.2f} N" if rmse.notna().any() else "–"
            cells.append(f"stops {k}/{n}, peak {peak_s}, RMSE {rmse_s}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
