"""Validation of the per-step inputs of the stiffness QP and the tank.

All solvers share these checks so that bad input fails the same way whatever
the backend: a :class:`~vicbench.errors.ConfigError` whose message starts with
the input's name. NaN/inf are always rejected:

* vectors: ``"<name>: values must be finite, got [nan, 0.0, 0.0]"`` (the
  message of :func:`vicbench.validation.as_vector`);
* scalars: ``"<name>: expected a finite number, got nan"``.

The exact solver reads its inputs through a faster path and only falls back to
these functions to build the error message, so the messages are identical.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vicbench.errors import ConfigError
from vicbench.optimize.params import Vec3
from vicbench.validation import as_vector

__all__ = [
    "StepInputs",
    "step_floats",
    "validate_scalar",
    "validate_step_inputs",
    "validate_vec3",
    "validate_window",
    "validate_window_inputs",
]

StepInputs = tuple[Vec3, Vec3, Vec3, Vec3, float, float]
"""``(e, xd, F_d, k_prev, T_prev, dt)`` as Python floats."""


_ndarray = np.ndarray


def validate_vec3(name: str, value: Any, *, nonnegative: bool = False) -> Vec3:
    """Return ``value`` as three finite Python floats or raise ``ConfigError`` naming ``name``.

    A scalar is broadcast to the three axes. With ``nonnegative`` every element
    must be >= 0.
    """
    try:
        arr = as_vector(name, value, 3)
    except ConfigError:
        raise
    except (TypeError, ValueError, OverflowError) as exc:
        raise ConfigError(f"{name}: expected 3 finite numbers, got {value!r}") from exc
    if nonnegative and bool(np.any(arr < 0.0)):
        raise ConfigError(f"{name}: every element must be >= 0.0, got {arr.tolist()}")
    a, b, c = arr.tolist()
    return (a, b, c)


def validate_scalar(name: str, value: Any, *, low: float = -math.inf, low_inclusive: bool = True) -> float:
    """Return ``value`` as a finite float ``>= low`` (``> low`` if not inclusive) or raise ``ConfigError``."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value.item()
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ConfigError(f"{name}: expected a number, got {value!r}")
    try:
        v = float(value)
    except OverflowError:
        v = math.inf if value > 0 else -math.inf
    if not math.isfinite(v):
        raise ConfigError(f"{name}: expected a finite number, got {v}")
    if (v < low) if low_inclusive else (v <= low):
        op = ">=" if low_inclusive else ">"
        raise ConfigError(f"{name}: {v} is outside the allowed range: must be {op} {low}")
    return v


def validate_step_inputs(e: Any, xd: Any, F_d: Any, k_prev: Any, T_prev: Any, dt: Any) -> StepInputs:
    """Validate the inputs of one QP step and return them as Python floats.

    Args:
        e: pose error ``x - x_d`` [m], 3 finite values.
        xd: end-effector velocity [m/s], 3 finite values.
        F_d: desired interaction force [N], 3 finite values.
        k_prev: previous stiffness [N/m], 3 finite values >= 0 (damping, eq. 16).
        T_prev: tank energy before the step [J], finite, >= 0.
        dt: control period [s], finite, > 0.

    Raises:
        ConfigError: naming the first offending input.
    """
    return (
        validate_vec3("e", e),
        validate_vec3("xd", xd),
        validate_vec3("F_d", F_d),
        validate_vec3("k_prev", k_prev, nonnegative=True),
        validate_scalar("T_prev", T_prev, low=0.0),
        validate_scalar("dt", dt, low=0.0, low_inclusive=False),
    )


def step_floats(e: Any, xd: Any, F_d: Any, k_prev: Any, T_prev: Any, dt: Any) -> tuple[float, ...]:
    """The 14 step inputs ``(e, xd, F_d, k_prev, T_prev, dt)`` as Python floats, checked.

    Fast path on Python floats (NumPy arrays read once with ``tolist``); anything it cannot vouch for goes to
    :func:`validate_step_inputs`, which raises :class:`ConfigError` naming the input or returns the values.
    """
    try:
        e0, e1, e2 = e.tolist() if type(e) is _ndarray else e
        v0, v1, v2 = xd.tolist() if type(xd) is _ndarray else xd
        f0, f1, f2 = F_d.tolist() if type(F_d) is _ndarray else F_d
        p0, p1, p2 = k_prev.tolist() if type(k_prev) is _ndarray else k_prev
        # "+ 0.0" rejects strings; bools are sent to the validator (which rejects them) via NaN
        tp = T_prev if type(T_prev) is float else float(T_prev + 0.0) if type(T_prev) is not bool else math.nan
        h = dt if type(dt) is float else float(dt + 0.0) if type(dt) is not bool else math.nan
        s = e0 + e1 + e2 + v0 + v1 + v2 + f0 + f1 + f2 + p0 + p1 + p2 + tp + h
        if type(s) is not float:  # NumPy scalars in a tuple/list: ~4x slower arithmetic than floats
            e0, e1, e2, v0, v1, v2 = float(e0), float(e1), float(e2), float(v0), float(v1), float(v2)
            f0, f1, f2, p0, p1, p2 = float(f0), float(f1), float(f2), float(p0), float(p1), float(p2)
            s = e0 + e1 + e2 + v0 + v1 + v2 + f0 + f1 + f2 + p0 + p1 + p2 + tp + h
        # s - s is NaN iff some value is NaN/inf (or the finite sum overflowed: the validator decides)
        ok = s - s == 0.0 and p0 >= 0.0 and p1 >= 0.0 and p2 >= 0.0 and tp >= 0.0 and h > 0.0
    except (TypeError, ValueError, OverflowError):
        ok = False
    if ok:
        return (e0, e1, e2, v0, v1, v2, f0, f1, f2, p0, p1, p2, tp, h)
    (e0, e1, e2), (v0, v1, v2), (f0, f1, f2), (p0, p1, p2), tp, h = validate_step_inputs(e, xd, F_d, k_prev, T_prev, dt)
    return (e0, e1, e2, v0, v1, v2, f0, f1, f2, p0, p1, p2, tp, h)


def validate_window(name: str, value: Any, n: int | None) -> np.ndarray:
    """``value`` as a finite (N, 3) float array (a (3,) vector is N = 1; ``n`` fixes N), naming ``name``."""
    arr = np.array(value, dtype=np.float64, copy=True)
    if arr.ndim == 1 and arr.shape == (3,) and n in (None, 1):
        arr = arr.reshape(1, 3)
    if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] < 1 or (n is not None and arr.shape[0] != n):
        want = f"({n}, 3)" if n is not None else "(N, 3) with N >= 1"
        raise ConfigError(f"{name}: expected shape {want}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name}: values must be finite, got {arr.tolist()}")
    return arr


def validate_window_inputs(
    e: Any, xd: Any, F_d: Any, k_prev: Any, T_prev: Any, dt: Any
) -> tuple[np.ndarray, np.ndarray, np.ndarray, Vec3, float, float]:
    """Validate the inputs of an N-step window.

    ``e``, ``xd``, ``F_d`` are predictions over the window with shape (N, 3)
    (a single (3,) vector means N = 1); ``k_prev``, ``T_prev``, ``dt`` as in
    :func:`validate_step_inputs`. Returns float64 copies.
    """
    e_w = validate_window("e", e, None)
    n = int(e_w.shape[0])
    xd_w = validate_window("xd", xd, n)
    fd_w = validate_window("F_d", F_d, n)
    return (
        e_w,
        xd_w,
        fd_w,
        validate_vec3("k_prev", k_prev, nonnegative=True),
        validate_scalar("T_prev", T_prev, low=0.0),
        validate_scalar("dt", dt, low=0.0, low_inclusive=False),
    )
