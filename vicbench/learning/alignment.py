"""Time alignment of demonstrations of different durations before fitting.

Two methods, both resampling every demonstration onto one grid
``t' in [0, T_mean]`` where ``T_mean`` is the mean duration:

``"linear"`` (default) -- linear time normalisation. Demo ``i`` of duration
    ``T_i`` is read at source time ``t_i0 + t' * T_i / T_mean``, i.e. on a
    common phase ``s = t' / T_mean in [0, 1]``. This is the right model for a
    teacher who repeats the same motion uniformly faster or slower, it cannot
    distort the shape of a profile, and the fitted model's time axis is the
    mean of the demonstrations'. It is the default because the demonstrations
    are repetitions of one scripted task.
``"dtw"`` -- dynamic time warping on position. Each demo is first linearly
    normalised, then warped onto the *reference* demo (the one whose duration
    is closest to the mean) by the DTW path between their 3-D positions,
    computed on a coarse grid (``dtw_rate_hz``). The path is turned into a
    smooth monotone warp (moving average of its displacement over
    ``dtw_smoothing_s``, end points pinned, PCHIP interpolation). Use it when
    phases are stretched non-uniformly (e.g. a long pause in one demo).

Velocity consistency. If the aligned demo is ``x'(t') = x_i(w(t'))`` with a
warp ``w`` (source time as a function of aligned time), the chain rule gives

.. math::

    \\dot x'(t') = \\dot x_i(w(t'))\\, w'(t'),

so recorded velocities are multiplied by the warp slope: ``T_i / T_mean``
for linear normalisation (a demo longer than the mean is sped up), times the
local DTW slope for ``"dtw"``. Forces are not rescaled: they are quasi-static
interaction forces, not time derivatives.

Resampling is by linear interpolation (point sampling, no low-pass filter), so
the spread of the resampled data is the spread of the recorded data; the GMM
covariance, and the GMR band built from it, keep the demonstrations'
variability including sensor noise.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final, Literal

import numpy as np
from scipy.interpolate import PchipInterpolator
from scipy.ndimage import uniform_filter1d
from scipy.spatial.distance import cdist

from vicbench.errors import ConfigError
from vicbench.learning.demonstration import Demonstration
from vicbench.validation import check_range

AlignmentMethod = Literal["linear", "dtw"]
ALIGNMENT_METHODS: Final[tuple[str, ...]] = ("linear", "dtw")


@dataclass(frozen=True, eq=False)
class AlignedDemos:
    """Demonstrations resampled on one common time grid.

    Attributes:
        t: ``(M,)`` aligned time, s, from 0 to the mean duration.
        x_d: ``(n, M, 3)`` desired positions, m.
        xd_d: ``(n, M, 3)`` desired velocities rescaled by the warp slope, m/s.
        f_ext_hat: ``(n, M, 3)`` estimated interaction forces, N.
        durations: ``(n,)`` original durations, s.
        method: the alignment method used.
    """

    t: np.ndarray
    x_d: np.ndarray
    xd_d: np.ndarray
    f_ext_hat: np.ndarray
    durations: np.ndarray
    method: str

    @property
    def n_demos(self) -> int:
        """Number of demonstrations n."""
        return int(self.x_d.shape[0])

    @property
    def mean_duration(self) -> float:
        """Duration of the common grid, s (mean of :attr:`durations`)."""
        return float(self.t[-1])

    def stacked(self) -> np.ndarray:
        """The GMM data matrix ``(n * M, 10)`` with rows ``[t, x, y, z, vx, vy, vz, fx, fy, fz]``."""
        n, m = self.n_demos, self.t.shape[0]
        time = np.broadcast_to(self.t[None, :, None], (n, m, 1))
        return np.concatenate([time, self.x_d, self.xd_d, self.f_ext_hat], axis=2).reshape(n * m, 10)


def align_demos(
    demos: Sequence[Demonstration],
    *,
    method: AlignmentMethod = "linear",
    rate_hz: float = 1000.0,
    dtw_rate_hz: float = 10.0,
    dtw_smoothing_s: float = 0.5,
) -> AlignedDemos:
    """Resample ``demos`` onto a common grid of ``rate_hz`` spanning the mean duration.

    Args:
        demos: at least one demonstration.
        method: ``"linear"`` or ``"dtw"`` (see the module docstring).
        rate_hz: sample rate of the output grid, Hz (its step is adjusted so
            that the grid ends exactly at the mean duration).
        dtw_rate_hz: rate of the coarse grid the DTW path is computed on, Hz.
        dtw_smoothing_s: width of the moving average applied to the DTW warp, s.
    """
    if len(demos) == 0:
        raise ConfigError("demos: expected at least one demonstration, got 0")
    if method not in ALIGNMENT_METHODS:
        raise ConfigError(f"method: unknown alignment {method!r}; expected one of {list(ALIGNMENT_METHODS)}")
    check_range("rate_hz", rate_hz, 0.0, low_inclusive=False)
    check_range("dtw_rate_hz", dtw_rate_hz, 0.0, low_inclusive=False)
    check_range("dtw_smoothing_s", dtw_smoothing_s, 0.0)
    durations = np.array([demo.duration for demo in demos], dtype=np.float64)
    mean_duration = float(np.mean(durations))
    grid = np.linspace(0.0, mean_duration, round(mean_duration * rate_hz) + 1)
    # warps[i]: source time (relative to the demo's start, after linear
    # normalisation to mean_duration) at each grid time, and its slope.
    warps = [(grid, np.ones_like(grid)) for _ in demos]
    if method == "dtw" and len(demos) > 1:
        reference = int(np.argmin(np.abs(durations - mean_duration)))
        coarse = np.linspace(0.0, mean_duration, max(round(mean_duration * dtw_rate_hz) + 1, 2))
        positions = [_resample(demo, coarse * demo.duration / mean_duration, 1.0)[0] for demo in demos]
        for i in range(len(demos)):
            if i != reference:
                warps[i] = _dtw_warp(positions[reference], positions[i], coarse, grid, dtw_smoothing_s)
    x_d, xd_d, f_ext = [], [], []
    for demo, (source, slope) in zip(demos, warps, strict=True):
        ratio = demo.duration / mean_duration
        x, xd, f = _resample(demo, source * ratio, slope * ratio)
        x_d.append(x)
        xd_d.append(xd)
        f_ext.append(f)
    return AlignedDemos(
        t=grid,
        x_d=np.stack(x_d),
        xd_d=np.stack(xd_d),
        f_ext_hat=np.stack(f_ext),
        durations=durations,
        method=method,
    )


def dtw_path(reference: np.ndarray, query: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Optimal DTW alignment path between two ``(n, d)`` and ``(m, d)`` sequences.

    Local cost: Euclidean distance; steps (1, 0), (0, 1), (1, 1); the path
    runs from ``(0, 0)`` to ``(n - 1, m - 1)``. Each row of the accumulated
    cost is computed in closed form: with ``a_j = c_j + min(D[i-1, j-1], D[i-1, j])``
    and ``C = cumsum(c)``, the recursion ``D_j = min(a_j, D_{j-1} + c_j)`` is
    ``D = C + minimum.accumulate(a - C)``. Memory ``O(n m)``.

    Returns the index arrays ``(ref_idx, query_idx)``, both non-decreasing.
    """
    cost = cdist(np.asarray(reference, dtype=np.float64), np.asarray(query, dtype=np.float64))
    n, m = cost.shape
    acc = np.empty((n, m))
    acc[0] = np.cumsum(cost[0])
    for i in range(1, n):
        prev = acc[i - 1]
        best = prev.copy()
        np.minimum(prev[1:], prev[:-1], out=best[1:])
        row_cumsum = np.cumsum(cost[i])
        acc[i] = np.minimum.accumulate(cost[i] + best - row_cumsum) + row_cumsum
    i, j = n - 1, m - 1
    path = [(i, j)]
    while i > 0 or j > 0:
        if i == 0:
            j -= 1
        elif j == 0:
            i -= 1
        else:
            step = int(np.argmin((acc[i - 1, j - 1], acc[i - 1, j], acc[i, j - 1])))
            i, j = (i - 1, j - 1) if step == 0 else (i - 1, j) if step == 1 else (i, j - 1)
        path.append((i, j))
    idx = np.array(path[::-1])
    return idx[:, 0], idx[:, 1]


def _dtw_warp(
    ref_pos: np.ndarray, query_pos: np.ndarray, coarse: np.ndarray, grid: np.ndarray, smoothing_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """Smooth monotone warp (query time as a function of reference time) and its slope on ``grid``."""
    ref_idx, query_idx = dtw_path(ref_pos, query_pos)
    step = coarse[1] - coarse[0]
    counts = np.bincount(ref_idx, minlength=coarse.shape[0])
    mean_query = np.bincount(ref_idx, weights=query_idx, minlength=coarse.shape[0]) / counts
    displacement = mean_query * step - coarse
    width = max(round(smoothing_s / step), 1)
    displacement = uniform_filter1d(displacement, size=width, mode="nearest")
    phase = coarse / coarse[-1]
    displacement -= displacement[0] + (displacement[-1] - displacement[0]) * phase  # pin both ends
    warp = np.clip(np.maximum.accumulate(coarse + displacement), 0.0, coarse[-1])
    interpolant = PchipInterpolator(coarse, warp)
    return interpolant(grid), np.maximum(interpolant.derivative()(grid), 0.0)


def _resample(demo: Demonstration, source: np.ndarray, velocity_scale: np.ndarray | float) -> tuple[np.ndarray, ...]:
    """Interpolate position, velocity (times ``velocity_scale``) and force at ``t0 + source``."""
    times = demo.t[0] + source
    out = []
    for name in ("x_d", "xd_d", "f_ext_hat"):
        values = getattr(demo, name)
        out.append(np.stack([np.interp(times, demo.t, values[:, k]) for k in range(3)], axis=1))
    out[1] = out[1] * np.reshape(velocity_scale, (-1, 1))
    return tuple(out)
