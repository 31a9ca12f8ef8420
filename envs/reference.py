"""The learned reference the environments follow, and its phases.

The default model (``vicbench/data/reference_default.npz``) ships with the
package and is regenerated from scratch by ``vicbench teach`` +
``vicbench learn`` with fixed seeds. GMR is precomputed on the 1 kHz control
grid once per model file and cached per process and on disk (next to the compiled
kernels, keyed by the model file's bytes and the code that evaluates it), so a new
process loads the arrays instead of conditioning the mixture 62 000 times.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.resources
import itertools
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vicbench.errors import ConfigError
from vicbench.learning.model_io import load_model
from vicbench.learning.reference import ReferenceTrajectory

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


_CODE = (
    "envs/reference.py",
    "learning/gmr.py",
    "learning/reference.py",
    "learning/gmm_model.py",
    "learning/model_io.py",
)


def _disk_cache_path(path: str, threshold: float) -> Path | None:
    """Where the evaluated reference of model file ``path`` is cached (None: no writable cache)."""
    from vicbench.kernels.jit import CACHE_DIR

    if CACHE_DIR is None:
        return None
    root = Path(str(importlib.resources.files("vicbench")))
    h = hashlib.sha256(f"numpy {np.__version__} threshold {threshold!r}".encode())
    for name in _CODE:
        h.update((root / name).read_bytes())
    h.update(Path(path).read_bytes())
    return CACHE_DIR.parent / "vicbench-references" / f"{h.hexdigest()[:24]}.npz"


def _read_cached(cache: Path, path: str) -> Reference | None:
    try:
        with np.load(cache) as z:
            mean, std, phase, windows = z["mean"], z["force_std"], z["phase_of_tick"], z["windows"]
            t_start, rate_hz = float(z["t_start"]), float(z["rate_hz"])
    except (OSError, KeyError, ValueError):
        return None
    std.flags.writeable = False
    phase.flags.writeable = False
    slim = ReferenceTrajectory(t_start=t_start, rate_hz=rate_hz, mean=mean, covariance=None)
    return Reference(slim, std, tuple((float(a), float(b)) for a, b in windows), phase, path)


def _write_cached(cache: Path, ref: Reference) -> None:
    """Write atomically (a temporary file renamed into place); a failure only costs the next process time."""
    try:
        cache.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=cache.parent, suffix=".tmp")
    except OSError:
        return
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(
                f,
                mean=ref.trajectory.mean,
                force_std=ref.force_std,
                phase_of_tick=ref.phase_of_tick,
                windows=np.array(ref.windows, dtype=np.float64),
                t_start=ref.trajectory.t_start,
                rate_hz=ref.trajectory.rate_hz,
            )
        os.replace(tmp, cache)
    except OSError:
        Path(tmp).unlink(missing_ok=True)


@functools.lru_cache(maxsize=4)
def _load(path: str, threshold: float, stamp: tuple[int, int]) -> Reference:
    """``stamp`` (mtime_ns, size) makes a rewritten file a new cache entry."""
    cache = _disk_cache_path(path, threshold)
    if cache is not None and cache.is_file():
        ref = _read_cached(cache, path)
        if ref is not None:
            return ref
    ref = evaluate_reference(path, threshold)
    if cache is not None:
        _write_cached(cache, ref)
    return ref


def evaluate_reference(path: str, threshold: float) -> Reference:
    """GMR of model file ``path`` on the 1 kHz grid, its force std and phases (no cache)."""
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
