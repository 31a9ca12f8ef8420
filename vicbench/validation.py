"""Boundary validation helpers: broadcast, copy and check arrays and scalars.

These are used at every public boundary (constructors, config loading, env
actions) so that bad input fails early with a message naming the field.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vicbench.errors import ConfigError


def as_vector(name: str, value: Any, size: int, *, finite: bool = True) -> np.ndarray:
    """Return ``value`` as a fresh float64 vector of length ``size``.

    A scalar is broadcast to ``size``. Raises :class:`ConfigError` naming
    ``name`` when the shape is wrong or (with ``finite``) a value is NaN/inf.
    """
    arr = np.array(value, dtype=np.float64, copy=True)
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    if arr.shape != (size,):
        raise ConfigError(f"{name}: expected a scalar or shape ({size},), got shape {arr.shape}")
    if finite and not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name}: values must be finite, got {arr.tolist()}")
    return arr


def check_range(
    name: str,
    value: float,
    low: float = -math.inf,
    high: float = math.inf,
    *,
    low_inclusive: bool = True,
    high_inclusive: bool = True,
) -> float:
    """Check that scalar ``value`` lies in the interval and return it as float."""
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{name}: expected a number, got {value!r}") from exc
    if not math.isfinite(v) and not (math.isinf(v) and (math.isinf(low) or math.isinf(high))):
        raise ConfigError(f"{name}: expected a finite number, got {v}")
    ok_low = v >= low if low_inclusive else v > low
    ok_high = v <= high if high_inclusive else v < high
    if not (ok_low and ok_high):
        lb = "[" if low_inclusive else "("
        hb = "]" if high_inclusive else ")"
        raise ConfigError(f"{name}: {v} is outside the allowed range {lb}{low}, {high}{hb}")
    return v


def check_all_in_range(
    name: str, arr: np.ndarray, low: float = -math.inf, high: float = math.inf, *, strict_low: bool = False
) -> np.ndarray:
    """Check every element of ``arr`` against a range; return ``arr``."""
    bad = (arr <= low) if strict_low else (arr < low)
    bad |= arr > high
    if np.any(bad):
        op = ">" if strict_low else ">="
        raise ConfigError(f"{name}: every element must be {op} {low} and <= {high}, got {np.asarray(arr).tolist()}")
    return arr
