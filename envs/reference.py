"""The learned reference the environments follow, and its phases.

The default model (``vicbench/data/reference_default.npz``) ships with the
package and is regenerated from scratch by ``vicbench teach`` +
``vicbench learn`` with fixed seeds. GMR is precomputed on the 1 kHz control
grid once per model file and cached per process.
"""

from __future__ import annotations

import functools
import importlib.resources
import itertools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vicbench.errors import ConfigError
from vicbench.learning import ReferenceTrajectory, load_model

DEFAULT_REFERENCE = "reference_default.npz"


def default_reference_path() -> Path:
    """Path of the learned model shipped with vicbench."""
    return Path(str(importlib.resources.files("vicbench") / "data" / DEFAULT_REFERENCE))


@dataclass(frozen=True)
class Reference:
    """A reference trajectory on the control grid and the windows of its phases."""

    trajectory: ReferenceTrajectory
    force_std: np.ndarray
    windows: tuple[tuple[float, float], ...]
    phase_of_tick: np.ndarray
    path: str

    @property
    def duration(self) -> float:
        return self.trajectory.t_end


def _runs(mask: np.ndarray) -> list[tuple[int, int, bool]]:
    edges = np.flatnonzero(np.diff(mask.astype(np.int8))) + 1
    bounds = np.concatenate([[0], edges, [len(mask)]])
    return [(int(a), int(b), bool(mask[a])) for a, b in itertools.pairwise(bounds)]


def phase_windows(
    times: np.ndarray, force_z: np.ndarray, threshold: float, min_duration: float = 0.3
) -> list[tuple[float, float]]:
    """Alternating stroke / return windows from the reference normal force.

    A stroke is where F_d,z > threshold; dips shorter than ``min_duration`` s
    inside a stroke do not split it, and contact blips shorter than that are
    ignored. Stroke i is window 2 i (from its touch-down to its lift-off),
    return i is window 2 i + 1 (the gap to the next touch-down). The approach
    before the first stroke and the finish after the last one belong to no
    window (phase -1, free motion).
    """
    dt = times[1] - times[0] if len(times) > 1 else 1.0
    contact = force_z > threshold
    for a, b, c in _runs(contact):  # close short dips inside contact
        if not c and a > 0 and b < len(contact) and (b - a) * dt < min_duration:
            contact[a:b] = True
    strokes = [(a, b) for a, b, c in _runs(contact) if c and (b - a) * dt >= min_duration]
    if not strokes:
        raise ConfigError(f"reference: no contact phase (F_d,z > {threshold} N for >= {min_duration} s) found")
    windows: list[tuple[float, float]] = []
    for i, (a, b) in enumerate(strokes):
        windows.append((float(times[a]), float(times[b - 1])))
        if i + 1 < len(strokes):
            windows.append((float(times[b - 1]), float(times[strokes[i + 1][0]])))
    return windows


def _phase_of_tick(times: np.ndarray, windows: list[tuple[float, float]]) -> np.ndarray:
    phase = np.full(len(times), -1, dtype=np.int64)
    for i, (t0, t1) in enumerate(windows):
        phase[(times >= t0) & (times < t1)] = i
    phase[times == windows[-1][1]] = len(windows) - 1
    return phase


@functools.lru_cache(maxsize=4)
def _load(path: str, threshold: float, stamp: tuple[int, int]) -> Reference:
    """``stamp`` (mtime_ns, size) makes a rewritten file a new cache entry."""
    model = load_model(path)
    traj = ReferenceTrajectory.from_model(model, rate_hz=1000.0, t_start=0.0)
    std = traj.std[:, 6:9].copy()
    times = traj.times
    windows = phase_windows(times, traj.f_d[:, 2], threshold)
    phase = _phase_of_tick(times, windows)
    std.flags.writeable = False
    phase.flags.writeable = False
    # The covariance is not kept: only the force std is observed.
    slim = ReferenceTrajectory(t_start=traj.t_start, rate_hz=traj.rate_hz, mean=traj.mean, covariance=None)
    return Reference(slim, std, tuple(windows), phase, path)


def load_reference(path: str | Path | None, threshold: float) -> Reference:
    """The reference of model file ``path`` (None: the shipped default)."""
    p = default_reference_path() if path is None else Path(path)
    if not p.is_file():
        raise ConfigError(f"reference: model file {p} does not exist")
    stat = p.stat()
    return _load(str(p.resolve()), float(threshold), (stat.st_mtime_ns, stat.st_size))
