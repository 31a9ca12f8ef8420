"""A sweep's results grouped by its swept parameters, and a figure of a metric against one of them.

:func:`sweep_frame` joins ``episodes.csv`` with the swept values of each
episode (one column per swept parameter, named by its key, e.g.
``policy.OS.Q``; lists and mappings as JSON text). :func:`sweep_summary`
groups it by suite policy, suite condition and every swept parameter: mean
and sample std (``ddof = 1``) of each metric over the ok episodes (the
seeds). :func:`write_sweep_report` writes ``sweep_summary.csv``,
``sweep_summary.md`` and, when the sweep declares one, the figure
``figures/sweep_<metric>_vs_<param>.png`` (:func:`sweep_figure`).
"""

from __future__ import annotations

import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from vicbench.benchmark.schema import read_episodes_csv, summary_metric_names
from vicbench.benchmark.tables import SUMMARY_MD_METRICS
from vicbench.errors import ConfigError, DataFormatError
from vicbench.io_atomic import atomic_write_bytes, atomic_write_text

__all__ = ["SweepReport", "sweep_figure", "sweep_frame", "sweep_summary", "write_sweep_report"]

BASE_COLUMNS: tuple[str, ...] = ("base_policy", "base_condition")


@dataclass
class SweepReport:
    """What :func:`write_sweep_report` wrote."""

    frame: pd.DataFrame
    summary: pd.DataFrame
    markdown: str
    files: list[Path] = field(default_factory=list)


def _cell(value: Any) -> Any:
    if isinstance(value, (list, dict)):
        return json.dumps(value, sort_keys=True)
    return value


def sweep_frame(episodes: pd.DataFrame, plan: dict[str, Any]) -> pd.DataFrame:
    """``episodes`` with ``base_policy``, ``base_condition`` and one column per swept parameter."""
    params: list[str] = list(plan["params"])
    pol = {v["name"]: v for v in plan["policies"]}
    cond = {v["name"]: v for v in plan["conditions"]}
    out = episodes.copy()
    unknown = sorted(set(out["policy"]) - set(pol)) + sorted(set(out["condition"]) - set(cond))
    if unknown:
        raise DataFormatError(f"episodes table: {unknown[0]!r} is not a variant of the sweep")
    out.insert(0, "base_policy", [pol[p]["base"] for p in out["policy"]])
    out.insert(1, "base_condition", [cond[c]["base"] for c in out["condition"]])
    for i, key in enumerate(params):
        values = [
            _cell({**pol[p]["values"], **cond[c]["values"]}.get(key))
            for p, c in zip(out["policy"], out["condition"], strict=True)
        ]
        out.insert(2 + i, key, pd.Series(values, index=out.index, dtype=object))
    return out


def sweep_summary(frame: pd.DataFrame, params: list[str]) -> pd.DataFrame:
    """Mean and std over the ok episodes per (base policy, base condition, swept values), in first-seen order."""
    keys = [*BASE_COLUMNS, *params]
    metrics = list(summary_metric_names())
    rows = []
    grouped = frame.assign(_k=[json.dumps([str(x) for x in r], sort_keys=False) for r in frame[keys].itertuples(False)])
    for _, g in grouped.groupby("_k", sort=False):
        ok = g[g["status"] == "ok"]
        row: dict[str, Any] = {k: g[k].iloc[0] for k in keys}
        row.update(policy=g["policy"].iloc[0], condition=g["condition"].iloc[0])
        row.update(episodes=len(g), ok=len(ok), failed=len(g) - len(ok))
        for m in metrics:
            vals = pd.to_numeric(ok[m], errors="coerce").astype(float) if len(ok) else pd.Series(dtype=float)
            row[f"{m}_mean"] = float(vals.mean()) if len(vals) else math.nan
            row[f"{m}_std"] = float(vals.std(ddof=1)) if len(vals) > 1 else math.nan
        rows.append(row)
    return pd.DataFrame(rows)


def _value_text(value: Any) -> str:
    """A swept value for the table: floats to 6 significant digits (a random draw is 694.851, not 694.8506360015479).

    ``-`` where the parameter does not apply (LS in a sweep of OS's Q).
    """
    if value is None or (isinstance(value, float | np.floating) and not np.isfinite(value)):
        return "-"
    if isinstance(value, float | np.floating):
        return f"{float(value):.6g}"
    return str(value)


def _markdown(summary: pd.DataFrame, params: list[str], title: str) -> str:
    metrics = [m for m in SUMMARY_MD_METRICS if f"{m}_mean" in summary.columns]
    head = ["policy", "condition", *params, "ok", *metrics]
    lines = [f"# {title}", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for _, r in summary.iterrows():
        cells = [str(r["base_policy"]), str(r["base_condition"]), *(_value_text(r[p]) for p in params)]
        cells.append(f"{int(r['ok'])}/{int(r['episodes'])}")
        for m in metrics:
            mean, std = r[f"{m}_mean"], r[f"{m}_std"]
            cells.append(
                "-" if not np.isfinite(mean) else f"{mean:.4g}" + ("" if not np.isfinite(std) else f" ± {std:.2g}")
            )
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def sweep_figure(frame: pd.DataFrame, metric: str, param: str) -> bytes:
    """PNG of ``metric`` (mean ± std over ok episodes) against the swept ``param``, one line per policy x condition.

    Episodes are averaged over everything else that varies (seeds and other swept parameters).
    """
    if param not in frame.columns:
        raise ConfigError(f"param: {param!r} is not a swept parameter of this run")
    if metric not in frame.columns:
        raise ConfigError(f"metric: {metric!r} is not a column of the episodes table")
    frame = frame[frame[param].notna()]  # episodes the parameter does not apply to (another policy)
    ok = frame[frame["status"] == "ok"]
    raw = list(dict.fromkeys(frame[param]))
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in raw)
    order = sorted(raw) if numeric else raw
    xs = np.array(order, dtype=float) if numeric else np.arange(len(order), dtype=float)
    fig = Figure(figsize=(7, 4.5))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    for (bp, bc), g in ok.groupby(list(BASE_COLUMNS), sort=False):
        means, stds = [], []
        for v in order:
            vals = pd.to_numeric(g.loc[g[param] == v, metric], errors="coerce").astype(float)
            means.append(float(vals.mean()) if len(vals) else math.nan)
            stds.append(float(vals.std(ddof=1)) if len(vals) > 1 else 0.0)
        ax.errorbar(xs, means, yerr=stds, marker="o", capsize=3, label=f"{bp} - {bc}")
    if not numeric:
        ax.set_xticks(xs, [str(v) for v in order], rotation=20, fontsize=8)
    ax.set_xlabel(param)
    ax.set_ylabel(metric)
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    return buf.getvalue()


def write_sweep_report(run_dir: str | Path, plan: dict[str, Any]) -> SweepReport:
    """Write ``sweep_summary.csv``, ``sweep_summary.md`` and the declared figure from ``episodes.csv``."""
    run_dir = Path(run_dir)
    episodes = read_episodes_csv(run_dir / "episodes.csv")
    params = list(plan["params"])
    frame = sweep_frame(episodes, plan)
    summary = sweep_summary(frame, params)
    title = f"Sweep summary: {plan['sweep'].get('name', 'sweep')}"
    markdown = _markdown(summary, params, title)
    files = [run_dir / "sweep_summary.csv", run_dir / "sweep_summary.md"]
    atomic_write_text(files[0], summary.to_csv(index=False))
    atomic_write_text(files[1], markdown)
    fig = plan["sweep"].get("figure")
    if fig:
        path = run_dir / "figures" / f"sweep_{fig['metric']}_vs_{fig['param']}.png"
        atomic_write_bytes(path, sweep_figure(frame, fig["metric"], fig["param"]))
        files.append(path)
    return SweepReport(frame, summary, markdown, files)
