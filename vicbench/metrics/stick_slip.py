"""Stick-slip along the sliding direction x: a force-based intensity and a count of stick events.

Both look only at the *sliding ticks* S: contact phase, pad in contact and the
reference moving along x (``|v^d_x| >= SLIDING_SPEED_MIN``), grouped in
contiguous runs (a run never spans a phase change or a reference stop).

* **Intensity** (N): RMS of the high-pass-filtered ``F_x``, the force minus its
  centred moving mean over ``HIGHPASS_WINDOW_S``. Smooth sliding, even with a
  slowly varying friction force, gives ~0; the sawtooth friction force of
  stick-slip (build-up while stuck, drop when slipping) gives about
  ``peak_to_peak / (2 sqrt 3)``. Only ticks whose whole window lies inside one
  run count, so the force build-up at contact onset is not mistaken for it.
* **Events** (count): with the speed ratio ``r = v_x sign(v^d_x) / |v^d_x|``,
  a stick begins when ``r < STICK_RATIO`` and ends with a slip when
  ``r > SLIP_RATIO`` (hysteresis: chatter around one threshold is not
  counted). Each completed stick-then-slip inside a run is one event.
"""

from __future__ import annotations

import numpy as np

from vicbench.metrics.sampling import runs

__all__ = [
    "HIGHPASS_WINDOW_S",
    "SLIDING_SPEED_MIN",
    "SLIP_RATIO",
    "STICK_RATIO",
    "sliding_mask",
    "stick_events",
    "stick_slip_intensity",
]

SLIDING_SPEED_MIN: float = 0.01
"""Reference speed along x [m/s] above which the pad is supposed to slide."""

HIGHPASS_WINDOW_S: float = 0.2
"""Width of the moving mean removed from ``F_x`` [s]."""

STICK_RATIO: float = 0.2
"""Speed ratio below which the pad counts as stuck."""

SLIP_RATIO: float = 0.5
"""Speed ratio above which a stuck pad counts as slipping again."""


def sliding_mask(contact: np.ndarray, in_contact: np.ndarray, ref_vel_x: np.ndarray) -> np.ndarray:
    """The sliding ticks S: ``contact & in_contact & |ref_vel_x| >= SLIDING_SPEED_MIN``."""
    out: np.ndarray = np.asarray(contact, dtype=bool) & np.asarray(in_contact, dtype=bool)
    out &= np.abs(ref_vel_x) >= SLIDING_SPEED_MIN
    return out


def stick_slip_intensity(force_x: np.ndarray, mask: np.ndarray, dt: float) -> float:
    """RMS [N] of ``force_x`` minus its centred moving mean over ``HIGHPASS_WINDOW_S``, within runs of ``mask``.

    ``dt`` is the tick period [s]; the window has ``2 * round(W / (2 dt)) + 1``
    ticks. NaN when no run is as long as the window.
    """
    half = max(1, round(HIGHPASS_WINDOW_S / (2.0 * dt)))
    width = 2 * half + 1
    sq_sum, count = 0.0, 0
    for a, b in runs(mask):
        if b - a < width:
            continue
        f = np.asarray(force_x[a:b], dtype=np.float64)
        c = np.concatenate(([0.0], np.cumsum(f)))
        mean = (c[width:] - c[:-width]) / width
        hp = f[half : b - a - half] - mean
        sq_sum += float(np.sum(hp * hp))
        count += hp.size
    if count == 0:
        return float("nan")
    return float(np.sqrt(sq_sum / count))


def stick_events(vel_x: np.ndarray, ref_vel_x: np.ndarray, mask: np.ndarray) -> int:
    """Number of completed stick-then-slip events within runs of ``mask`` (see the module docstring)."""
    events = 0
    for a, b in runs(mask):
        ref = np.asarray(ref_vel_x[a:b], dtype=np.float64)
        r = np.asarray(vel_x[a:b], dtype=np.float64) * np.sign(ref) / np.abs(ref)
        # Hysteresis state: 1 stuck, 0 sliding, -1 undecided (keeps the previous state).
        s = np.where(r < STICK_RATIO, 1, np.where(r > SLIP_RATIO, 0, -1))
        if s[0] == -1:
            s[0] = 0
        defined = np.where(s >= 0, np.arange(s.size), 0)
        state = s[np.maximum.accumulate(defined)]
        events += int(np.count_nonzero((state[:-1] == 1) & (state[1:] == 0)))
    return events
