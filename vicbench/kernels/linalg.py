"""Small dense linear algebra for the 1 kHz kernels (sizes 3 to 10, loops the compiler unrolls).

Each routine writes into caller-provided arrays (no allocation at run time)
and reports failure by its return value, never by raising, so that a kernel
can hand the error back to Python. Oracles (tests): LAPACK ``dposv`` and
``dsyev`` through SciPy, and ``pinocchio.log3``.
"""

from __future__ import annotations

import math

import numpy as np

from vicbench.kernels.jit import kernel
from vicbench.kernels.scratch import empty1

_EPS = np.finfo(np.float64).eps
_TAYLOR_PREC = _EPS ** (1.0 / 3.0)  # below this angle log3 uses its series (as Pinocchio does)


@kernel
def cholesky(a: np.ndarray, n: int, low: np.ndarray) -> bool:
    """Lower-triangular ``low`` with ``low low^T = a[:n, :n]`` (reads the lower triangle); False if not SPD."""
    for j in range(n):
        s = a[j, j]
        for p in range(j):
            s -= low[j, p] * low[j, p]
        if not s > 0.0:
            return False
        d = math.sqrt(s)
        low[j, j] = d
        for i in range(j + 1, n):
            s = a[i, j]
            for p in range(j):
                s -= low[i, p] * low[j, p]
            low[i, j] = s / d
    return True


@kernel
def cholesky_solve(low: np.ndarray, n: int, b: np.ndarray, m: int) -> None:
    """Overwrite ``b[:n, :m]`` with ``(low low^T)^-1 b`` (forward then back substitution)."""
    for c in range(m):
        for i in range(n):
            s = b[i, c]
            for p in range(i):
                s -= low[i, p] * b[p, c]
            b[i, c] = s / low[i, i]
        for i in range(n - 1, -1, -1):
            s = b[i, c]
            for p in range(i + 1, n):
                s -= low[p, i] * b[p, c]
            b[i, c] = s / low[i, i]


MAX_EIGEN = 10
"""The largest ``n`` :func:`symmetric_eigen` takes."""
_PLAYERS = MAX_EIGEN + MAX_EIGEN % 2  # the round robin's players: n rounded up to even
_PAIRS = _PLAYERS // 2  # rotations in a round, at most


def _round_robin(max_players: int) -> np.ndarray:
    """``[m, r, i] = (p, q)``, p < q: the i-th pair of round r of a round robin of m (even) players (the circle
    method: player 0 against ring[0], ring[i] against ring[m - 1 - i], ring[k] = (k + r) % (m - 1) + 1)."""
    table = np.zeros((max_players + 1, max(max_players - 1, 1), max_players // 2, 2), dtype=np.int64)
    for m in range(2, max_players + 1, 2):
        ring = [(k % (m - 1)) + 1 for k in range(m - 1)]
        for r in range(m - 1):
            turn = [ring[(k + r) % (m - 1)] for k in range(m - 1)]
            pairs = [(0, turn[0])] + [(turn[i], turn[m - 1 - i]) for i in range(1, m // 2)]
            for i, (x, y) in enumerate(pairs):
                table[m, r, i] = (min(x, y), max(x, y))
    table.flags.writeable = False
    return table


_ROUND_ROBIN = _round_robin(_PLAYERS)
"""The rotation order of :func:`symmetric_eigen`: every pair once per sweep, in rounds of disjoint pairs."""


@kernel
def symmetric_eigen(a: np.ndarray, n: int, w: np.ndarray, v: np.ndarray, work: np.ndarray) -> None:
    """Eigenvalues ``w[:n]`` and orthonormal eigenvectors (columns of ``v[:n, :n]``) of symmetric ``a[:n, :n]``.

    Jacobi rotations in round-robin order (``work`` is an ``n x n`` scratch copy of ``a``): each sweep is
    ``m - 1`` rounds (``m``: ``n`` rounded up to even) of ``m / 2`` rotations on disjoint index pairs, all the
    rotations of every pair once. The rotations of a round touch different rows and columns, so their angles
    come from the same matrix and are computed together: their divisions and square roots overlap, where the
    cyclic order (``(0, 1), (0, 2), ...``) chains every rotation on the one before. Converges quadratically,
    like the cyclic order, and is accurate to rounding relative to ``||a||``.
    """
    if n > MAX_EIGEN:
        raise ValueError("symmetric_eigen: at most MAX_EIGEN (10) rows")
    for i in range(n):
        for j in range(n):
            work[i, j] = a[i, j]
            v[i, j] = 1.0 if i == j else 0.0
    m = n + (n % 2)
    pair_p = empty1(_PAIRS)
    pair_q = empty1(_PAIRS)
    cos = empty1(_PAIRS)
    sin = empty1(_PAIRS)
    for _sweep in range(60):
        off = 0.0
        scale = 0.0
        for i in range(n):
            scale += work[i, i] * work[i, i]
            for j in range(i + 1, n):
                off += work[i, j] * work[i, j]
        if off <= 1e-36 * scale or off == 0.0:
            break
        for r in range(m - 1):
            count = 0
            for i in range(m // 2):
                p = _ROUND_ROBIN[m, r, i, 0]
                q = _ROUND_ROBIN[m, r, i, 1]
                if q >= n or work[p, q] == 0.0:
                    continue
                pair_p[count] = p
                pair_q[count] = q
                count += 1
            for c in range(count):  # the angles of the round: independent of each other
                p, q = int(pair_p[c]), int(pair_q[c])
                apq = work[p, q]
                theta = (work[q, q] - work[p, p]) / (2.0 * apq)
                t = 1.0 / (abs(theta) + math.sqrt(theta * theta + 1.0))
                if theta < 0.0:
                    t = -t
                cs = 1.0 / math.sqrt(t * t + 1.0)
                cos[c] = cs
                sin[c] = t * cs
            for c in range(count):
                p, q = int(pair_p[c]), int(pair_q[c])
                cs, sn = cos[c], sin[c]
                for k in range(n):  # columns p, q
                    akp = work[k, p]
                    akq = work[k, q]
                    work[k, p] = cs * akp - sn * akq
                    work[k, q] = sn * akp + cs * akq
                for k in range(n):  # rows p, q
                    apk = work[p, k]
                    aqk = work[q, k]
                    work[p, k] = cs * apk - sn * aqk
                    work[q, k] = sn * apk + cs * aqk
                work[p, q] = 0.0
                work[q, p] = 0.0
                for k in range(n):
                    vkp = v[k, p]
                    vkq = v[k, q]
                    v[k, p] = cs * vkp - sn * vkq
                    v[k, q] = sn * vkp + cs * vkq
    for i in range(n):
        w[i] = work[i, i]


@kernel
def log3(r: np.ndarray, out: np.ndarray) -> None:
    """Rotation vector ``out`` (3,) of the rotation matrix ``r`` (3, 3): ``exp([out]_x) = r``.

    Same formula as Pinocchio's ``log3``: the matrix is re-orthonormalised, the angle
    comes from the trace (a series near 0), the axis from the antisymmetric part;
    within ``~eps^(1/3)`` of pi the axis comes from the symmetric part instead.
    """
    # Re-orthonormalise (columns): c0 = r0/|r0|, c1 = r1/|r1|, c2 = c0 x c1, c0 = c1 x c2.
    n0 = math.sqrt(r[0, 0] * r[0, 0] + r[1, 0] * r[1, 0] + r[2, 0] * r[2, 0])
    n1 = math.sqrt(r[0, 1] * r[0, 1] + r[1, 1] * r[1, 1] + r[2, 1] * r[2, 1])
    a0, a1, a2 = r[0, 0] / n0, r[1, 0] / n0, r[2, 0] / n0
    b0, b1, b2 = r[0, 1] / n1, r[1, 1] / n1, r[2, 1] / n1
    c0 = a1 * b2 - a2 * b1
    c1 = a2 * b0 - a0 * b2
    c2 = a0 * b1 - a1 * b0
    a0 = b1 * c2 - b2 * c1
    a1 = b2 * c0 - b0 * c2
    a2 = b0 * c1 - b1 * c0
    # m[i][j]: column 0 = a, 1 = b, 2 = c
    tr = a0 + b1 + c2
    cos_value = (tr - 1.0) / 2.0
    prec = _TAYLOR_PREC
    if cos_value >= -1.0 + prec:
        if tr <= 3.0 - prec:
            theta = math.acos(cos_value)
        else:
            theta = math.sqrt(2.0 * (1.0 - cos_value) + _EPS * _EPS)
        u0 = 0.5 * (b2 - c1)  # m21 - m12
        u1 = 0.5 * (c0 - a2)  # m02 - m20
        u2 = 0.5 * (a1 - b0)  # m10 - m01
        if theta >= prec:
            t = theta / math.sin(theta)
        else:
            sq = u0 * u0 + u1 * u1 + u2 * u2
            t = 1.0 + sq / 6.0 + sq * sq * 3.0 / 40.0
        out[0] = t * u0
        out[1] = t * u1
        out[2] = t * u2
        return
    # Near pi: r = cos I + sin [u]_x + (1 - cos) u u^T; |u_i| from the largest diagonal entry, the sign from
    # the antisymmetric part (sin > 0), the other components from the symmetric part; theta by atan2.
    u0 = 0.5 * (b2 - c1)
    u1 = 0.5 * (c0 - a2)
    u2 = 0.5 * (a1 - b0)
    theta = math.atan2(math.sqrt(u0 * u0 + u1 * u1 + u2 * u2), cos_value)
    one_minus = 1.0 - cos_value
    if a0 >= b1 and a0 >= c2:
        x = math.sqrt(max((a0 - cos_value) / one_minus, 0.0))
        x = -x if u0 < 0.0 else x
        y = (b0 + a1) / (2.0 * one_minus * x)
        z = (c0 + a2) / (2.0 * one_minus * x)
    elif b1 >= c2:
        y = math.sqrt(max((b1 - cos_value) / one_minus, 0.0))
        y = -y if u1 < 0.0 else y
        x = (b0 + a1) / (2.0 * one_minus * y)
        z = (c1 + b2) / (2.0 * one_minus * y)
    else:
        z = math.sqrt(max((c2 - cos_value) / one_minus, 0.0))
        z = -z if u2 < 0.0 else z
        x = (c0 + a2) / (2.0 * one_minus * z)
        y = (c1 + b2) / (2.0 * one_minus * z)
    norm = math.sqrt(x * x + y * y + z * z)
    out[0] = theta * x / norm
    out[1] = theta * y / norm
    out[2] = theta * z / norm
