"""Declared schemas of the results tables, and their validation on load.

``episodes.csv`` has one row per episode: the identification columns, every
metric of :data:`~vicbench.metrics.METRICS` (empty for failed episodes), the
run columns, then optional ``stat_<key>`` columns (numbers a policy reports
through ``episode_stats()``). ``summary.csv`` has one row per policy x
condition: counts, then ``<metric>_mean`` and ``<metric>_std`` over the
successful episodes (std with ``ddof = 1``, empty with a single episode).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Literal, NamedTuple

import numpy as np
import pandas as pd

from vicbench.errors import DataFormatError
from vicbench.metrics import METRICS, WINDOW_METRICS

__all__ = [
    "EPISODE_COLUMNS",
    "STATUSES",
    "STAT_PREFIX",
    "SUMMARY_ID_COLUMNS",
    "WINDOW_COLUMNS",
    "Column",
    "ColumnKind",
    "read_episodes_csv",
    "read_summary_csv",
    "read_windows_csv",
    "summary_metric_names",
    "validate_episodes_table",
    "validate_summary_table",
    "validate_windows_table",
]

ColumnKind = Literal["str", "int", "float", "bool"]

STATUSES: tuple[str, ...] = ("ok", "policy_error", "env_error")
"""Episode outcomes: ``ok``; ``policy_error`` (the policy raised or returned a bad action);
``env_error`` (the environment, its construction or the metrics failed)."""

STAT_PREFIX: str = "stat_"
"""Prefix of the optional per-policy statistic columns."""


class Column(NamedTuple):
    """A declared column: name, value kind, unit and description."""

    name: str
    kind: ColumnKind
    unit: str
    description: str


_ID_COLUMNS: tuple[Column, ...] = (
    Column("policy", "str", "-", "Policy label."),
    Column("condition", "str", "-", "Condition name (nominal, disturbed, ...)."),
    Column("seed", "int", "1", "Episode seed."),
    Column("status", "str", "-", f"One of {', '.join(STATUSES)}."),
    Column("error", "str", "-", "One-line error message; empty when status is ok."),
    Column("policy_name", "str", "-", "Policy name or import path as resolved by make_policy."),
    Column("env_id", "str", "-", "Gymnasium id of the environment."),
)
_RUN_COLUMNS: tuple[Column, ...] = (
    Column("decisions", "int", "1", "Policy decisions (env.step calls) made."),
    Column("wall_s", "float", "s", "Wall-clock time of the episode: gym.make to metrics."),
    Column("ticks_per_s", "float", "1/s", "Control ticks simulated per wall-clock second (reset to episode end)."),
)

EPISODE_COLUMNS: tuple[Column, ...] = (
    *_ID_COLUMNS,
    *(Column(m.name, m.kind, m.unit, m.definition) for m in METRICS),
    *_RUN_COLUMNS,
)
"""Columns of ``episodes.csv``, in order (``stat_*`` columns may follow)."""

SUMMARY_ID_COLUMNS: tuple[Column, ...] = (
    Column("policy", "str", "-", "Policy label."),
    Column("condition", "str", "-", "Condition name."),
    Column("episodes", "int", "1", "Episodes of this policy x condition."),
    Column("ok", "int", "1", "Episodes with status ok (the ones averaged)."),
    Column("failed", "int", "1", "Episodes with another status."),
)
"""Leading columns of ``summary.csv``."""


WINDOW_COLUMNS: tuple[Column, ...] = (
    Column("policy", "str", "-", "Policy label."),
    Column("condition", "str", "-", "Condition name."),
    Column("seed", "int", "1", "Episode seed."),
    Column("window", "int", "1", "Index of the window in record.disturbance_windows."),
    Column("name", "str", "-", "Disturbance name."),
    Column("t0", "float", "s", "Window start."),
    Column("t1", "float", "s", "Window end."),
    *(
        Column(m, "int" if m == "ticks" else "float", "-", f"{m} over t0 <= t < t1 (see the episode metric)")
        for m in WINDOW_METRICS
    ),
)
"""Columns of ``windows.csv``: one row per episode and disturbance window (ok episodes only)."""


def summary_metric_names() -> tuple[str, ...]:
    """Metrics averaged in ``summary.csv``: every numeric or boolean metric, then the run columns."""
    names = [m.name for m in METRICS if m.kind != "str"]
    names += [c.name for c in _RUN_COLUMNS]
    return tuple(names)


def _coerce(df: pd.DataFrame, col: Column, where: str) -> None:
    s = df[col.name]
    try:
        if col.kind == "str":
            df[col.name] = s.astype(object).where(s.notna(), "").astype(str)
        elif col.kind == "float":
            df[col.name] = pd.to_numeric(s, errors="raise").astype(np.float64)
        elif col.kind == "int":
            num = pd.to_numeric(s, errors="raise")
            if bool(((num.dropna() % 1) != 0).any()):
                raise ValueError("non-integer values")
            df[col.name] = num.astype("Int64")
        else:
            mapping = {True: True, False: False, "True": True, "False": False, "true": True, "false": False}
            mapped = s.map(lambda v: pd.NA if pd.isna(v) else mapping.get(v, mapping.get(str(v), "bad")))
            if bool((mapped == "bad").any()):
                raise ValueError(f"non-boolean values {sorted(set(s[mapped == 'bad'].astype(str)))}")
            df[col.name] = mapped.astype("boolean")
    except (TypeError, ValueError) as exc:
        raise DataFormatError(f"{where}: column {col.name!r} is not of kind {col.kind} ({exc})") from exc


def _require(df: pd.DataFrame, columns: Sequence[Column], where: str) -> None:
    missing = [c.name for c in columns if c.name not in df.columns]
    if missing:
        raise DataFormatError(f"{where}: missing column(s) {missing}")


def validate_episodes_table(df: pd.DataFrame, *, where: str = "episodes table") -> pd.DataFrame:
    """Check and coerce an episodes table in place (and return it).

    Raises:
        DataFormatError: a declared column is missing or of the wrong kind, an
            unknown column that is not ``stat_*`` is present, a status is not
            one of :data:`STATUSES`, or (policy, condition, seed) repeats.
    """
    _require(df, EPISODE_COLUMNS, where)
    declared = {c.name for c in EPISODE_COLUMNS}
    extra = [c for c in df.columns if c not in declared and not str(c).startswith(STAT_PREFIX)]
    if extra:
        raise DataFormatError(f"{where}: unknown column(s) {extra} (extra columns must start with {STAT_PREFIX!r})")
    for col in EPISODE_COLUMNS:
        _coerce(df, col, where)
    for name in df.columns:
        if str(name).startswith(STAT_PREFIX):
            _coerce(df, Column(str(name), "float", "-", ""), where)
    bad = sorted(set(df["status"]) - set(STATUSES))
    if bad:
        raise DataFormatError(f"{where}: unknown status value(s) {bad}; expected {', '.join(STATUSES)}")
    if bool(df.duplicated(["policy", "condition", "seed"]).any()):
        raise DataFormatError(f"{where}: (policy, condition, seed) is not unique")
    return df


def validate_summary_table(df: pd.DataFrame, *, where: str = "summary table") -> pd.DataFrame:
    """Check and coerce a summary table in place (and return it); raises :class:`DataFormatError`."""
    _require(df, SUMMARY_ID_COLUMNS, where)
    stats = [Column(f"{m}_{s}", "float", "-", "") for m in summary_metric_names() for s in ("mean", "std")]
    _require(df, stats, where)
    for col in (*SUMMARY_ID_COLUMNS, *stats):
        _coerce(df, col, where)
    for name in df.columns:
        if str(name).startswith(STAT_PREFIX):
            _coerce(df, Column(str(name), "float", "-", ""), where)
    if bool(df.duplicated(["policy", "condition"]).any()):
        raise DataFormatError(f"{where}: (policy, condition) is not unique")
    return df


def validate_windows_table(df: pd.DataFrame, *, where: str = "windows table") -> pd.DataFrame:
    """Check and coerce a windows table in place (and return it); raises :class:`DataFormatError`."""
    _require(df, WINDOW_COLUMNS, where)
    extra = [c for c in df.columns if c not in {col.name for col in WINDOW_COLUMNS}]
    if extra:
        raise DataFormatError(f"{where}: unknown column(s) {extra}")
    for col in WINDOW_COLUMNS:
        _coerce(df, col, where)
    return df


def _read(path: str | Path) -> pd.DataFrame:
    path = Path(path)
    try:
        return pd.read_csv(path, keep_default_na=True)
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise DataFormatError(f"{path}: not a readable CSV table ({exc})") from exc


def read_episodes_csv(path: str | Path) -> pd.DataFrame:
    """Load and validate ``episodes.csv``."""
    return validate_episodes_table(_read(path), where=str(path))


def read_summary_csv(path: str | Path) -> pd.DataFrame:
    """Load and validate ``summary.csv``."""
    return validate_summary_table(_read(path), where=str(path))


def read_windows_csv(path: str | Path) -> pd.DataFrame:
    """Load and validate ``windows.csv``."""
    return validate_windows_table(_read(path), where=str(path))
