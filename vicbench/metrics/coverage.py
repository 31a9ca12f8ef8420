"""Wiped area: how much of the cleaning path the pad actually pressed on.

The path is the union of the stroke strips: every cleaning segment swept by
the pad footprint, an axis-aligned rectangle of size ``pad_size = (a_x, a_y)``
centred on the end-effector's (x, y). The wiped region is the union of the
footprints at the ticks where the pad presses (``in_contact`` and normal force
``F_z >= wipe_force``). Both regions are rasterised on the same square grid of
side ``h`` (default 5 mm):

* a point (segment sample or pad centre) marks the cell containing it; the
  segments are sampled every ``h / 2`` and consecutive pressing ticks farther
  apart than ``h / 2`` are joined by samples as well, so neither region has
  holes whatever the speed;
* a footprint covers the cells within ``floor(a_x / (2 h))`` columns and
  ``floor(a_y / (2 h))`` rows of its centre's cell (a box dilation computed
  with 2-D prefix sums).

Because both regions go through identical rasterisation, a pad that follows
every stroke from end to end while pressing gives exactly 1.0.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = ["DEFAULT_GRID_M", "wiped_fraction"]

DEFAULT_GRID_M: float = 0.005
"""Side of a raster cell [m]."""

Segment = tuple[tuple[float, float], tuple[float, float]]


def _sample_segments(strokes: Sequence[Segment], step: float) -> np.ndarray:
    pts = []
    for (x0, y0), (x1, y1) in strokes:
        length = math.hypot(x1 - x0, y1 - y0)
        n = max(2, math.ceil(length / step) + 1)
        s = np.linspace(0.0, 1.0, n)
        pts.append(np.column_stack((x0 + s * (x1 - x0), y0 + s * (y1 - y0))))
    return np.concatenate(pts, axis=0)


def _densify(points: np.ndarray, joined: np.ndarray, step: float) -> np.ndarray:
    """Insert samples every ``step`` between ``points[i]`` and ``points[i+1]`` where ``joined[i]``."""
    if points.shape[0] < 2:
        return points
    gaps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    need = joined & (gaps > step)
    if not np.any(need):
        return points
    extra = [points]
    for i in np.flatnonzero(need):
        n = math.ceil(gaps[i] / step)
        s = np.arange(1, n) / n
        extra.append(points[i] + s[:, None] * (points[i + 1] - points[i]))
    return np.concatenate(extra, axis=0)


def _dilate(marks: np.ndarray, kx: int, ky: int) -> np.ndarray:
    """Boolean box dilation of ``marks`` by ``(2 kx + 1, 2 ky + 1)`` via prefix sums (same shape out)."""
    nx, ny = marks.shape
    padded = np.zeros((nx + 2 * kx + 1, ny + 2 * ky + 1), dtype=np.int64)
    padded[kx + 1 : kx + 1 + nx, ky + 1 : ky + 1 + ny] = marks
    c = padded.cumsum(axis=0).cumsum(axis=1)
    wx, wy = 2 * kx + 1, 2 * ky + 1
    box = c[wx:, wy:] - c[:-wx, wy:] - c[wx:, :-wy] + c[:-wx, :-wy]
    out: np.ndarray = box > 0
    return out


def wiped_fraction(
    strokes: Sequence[Segment],
    pad_size: tuple[float, float],
    pos_xy: np.ndarray,
    pressing: np.ndarray,
    *,
    grid: float = DEFAULT_GRID_M,
) -> float:
    """Fraction in [0, 1] of the stroke strips covered by the pressing pad (see the module docstring).

    Args:
        strokes: cleaning segments ``((x0, y0), (x1, y1))`` [m].
        pad_size: pad footprint ``(a_x, a_y)`` [m].
        pos_xy: end-effector (x, y) per tick, shape (N, 2) [m].
        pressing: per tick, ``True`` where the pad counts as wiping, shape (N,).
        grid: raster cell side [m].

    Returns:
        The covered fraction, or NaN when there are no strokes.
    """
    if len(strokes) == 0:
        return float("nan")
    h = float(grid)
    kx = math.floor(pad_size[0] / (2.0 * h) + 1e-9)
    ky = math.floor(pad_size[1] / (2.0 * h) + 1e-9)
    target_pts = _sample_segments(strokes, h / 2.0)
    origin = target_pts.min(axis=0) - np.array([(kx + 1) * h, (ky + 1) * h])
    top = target_pts.max(axis=0) + np.array([(kx + 1) * h, (ky + 1) * h])
    nx, ny = (np.ceil((top - origin) / h).astype(int) + 1).tolist()
    # Grid padded by the kernel so that pad centres just outside still cover interior cells.
    shape = (nx + 2 * kx, ny + 2 * ky)
    offset = np.array([kx, ky])

    def mark(points: np.ndarray) -> np.ndarray:
        marks = np.zeros(shape, dtype=bool)
        if points.shape[0]:
            idx = np.floor((points - origin) / h).astype(np.int64) + offset
            ok = (idx[:, 0] >= 0) & (idx[:, 0] < shape[0]) & (idx[:, 1] >= 0) & (idx[:, 1] < shape[1])
            idx = idx[ok]
            marks[idx[:, 0], idx[:, 1]] = True
        return marks

    target = _dilate(mark(target_pts), kx, ky)
    press = np.asarray(pressing, dtype=bool)
    xy = np.asarray(pos_xy, dtype=np.float64)
    sel = np.flatnonzero(press)
    pts = xy[sel]
    joined = np.diff(sel) == 1 if sel.size > 1 else np.zeros(0, dtype=bool)
    covered = _dilate(mark(_densify(pts, joined, h / 2.0)), kx, ky)
    total = int(np.count_nonzero(target))
    return float(np.count_nonzero(target & covered)) / total
