"""Learning curves of ``vicbench train`` runs: one CSV per run, and the experience needed to reach a target.

A run's ``evaluations.csv`` has one row per evaluation episode; its curve has
one row per (evaluation, condition) with the episode means (:data:`CURVE_COLUMNS`).
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vicbench.errors import ConfigError
from vicbench.io_atomic import atomic_write_text

__all__ = ["CURVE_COLUMNS", "curve_rows", "first_reaching", "read_curve", "run_label", "write_curve"]

CURVE_COLUMNS: tuple[str, ...] = (
    "algo",
    "variant",
    "seed",
    "condition",
    "decisions",
    "hours",
    "episodes",
    "force_rmse_z",
    "success_rate",
    "safety_stops",
    "tank_min",
    "return",
)
"""Columns of a curve CSV. ``variant``: ``""`` or ``"residual-OS"``; ``safety_stops``: a count over the
``episodes``; ``force_rmse_z`` and ``tank_min``: means over the episodes where they are defined."""


def run_label(algo: str, variant: str) -> str:
    """``"PPO"``, ``"SAC"``, ``"SAC residual-OS"``: how a run's algorithm is named in tables and figures."""
    return algo.upper() + (f" {variant}" if variant else "")


def _mean(values: Iterable[str]) -> float:
    xs = [float(v) for v in values if v not in ("", None) and not math.isnan(float(v))]
    return float(np.mean(xs)) if xs else math.nan


def curve_rows(run: str | Path) -> list[dict[str, Any]]:
    """The curve of the run directory ``run`` (its ``config.json`` and ``evaluations.csv``)."""
    run = Path(run)
    try:
        config = json.loads((run / "config.json").read_text(encoding="utf-8"))
        with (run / "evaluations.csv").open(newline="", encoding="utf-8") as fh:
            rows = list(csv.DictReader(fh))
    except (OSError, json.JSONDecodeError) as exc:
        raise ConfigError(f"curve: {str(run)!r} is not a vicbench train run directory ({exc})") from exc
    groups: dict[tuple[int, str], list[dict[str, str]]] = {}
    for r in rows:
        groups.setdefault((int(r["steps"]), r["condition"]), []).append(r)
    variant = f"residual-{config['residual']}" if config.get("residual") else ""
    out = []
    for (steps, condition), g in sorted(groups.items()):
        out.append(
            {
                "algo": str(config["algo"]),
                "variant": variant,
                "seed": int(config["seed"]),
                "condition": condition,
                "decisions": steps,
                "hours": float(g[0]["hours"]),
                "episodes": len(g),
                "force_rmse_z": _mean(r["force_rmse_z"] for r in g),
                "success_rate": float(np.mean([r["success"] == "True" for r in g])),
                "safety_stops": int(sum(r["safety_stop"] == "True" for r in g)),
                "tank_min": _mean(r.get("tank_min", "") for r in g),
                "return": _mean(r["return"] for r in g),
            }
        )
    return out


def write_curve(run: str | Path, path: str | Path) -> list[dict[str, Any]]:
    """Write the curve of ``run`` to ``path`` (atomically) and return its rows."""
    rows = curve_rows(run)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(CURVE_COLUMNS), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(Path(path), buf.getvalue())
    return rows


def read_curve(path: str | Path) -> list[dict[str, Any]]:
    """A curve CSV written by :func:`write_curve`, with numbers parsed."""
    with Path(path).open(newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    missing = set(CURVE_COLUMNS) - set(rows[0] if rows else CURVE_COLUMNS)
    if missing:
        raise ConfigError(f"curve: {str(path)!r} lacks the columns {sorted(missing)}")
    ints, floats = {"seed", "decisions", "episodes", "safety_stops"}, {"hours", "force_rmse_z", "success_rate"}
    floats |= {"tank_min", "return"}
    out = []
    for r in rows:
        d: dict[str, Any] = dict(r)
        for k in ints:
            d[k] = int(r[k])
        for k in floats:
            d[k] = float(r[k]) if r[k] != "" else math.nan
        out.append(d)
    return out


def first_reaching(hours: Sequence[float], values: Sequence[float], target: float) -> float | None:
    """The first ``hours[i]`` with ``values[i] <= target`` (None: never)."""
    for h, v in zip(hours, values, strict=True):
        if not math.isnan(v) and v <= target:
            return float(h)
    return None
