"""The exact N = 1 stiffness QP (eq. 17) with the tank row, compiled: what the OS policy runs.

The algorithm (derivation: :mod:`vicbench.optimize.exact_solver`): per axis a
1-D quadratic on a box, coupled only by the tank row, whose multiplier is found
exactly by walking the (at most 6) breakpoints of a piecewise-linear function.
:class:`vicbench.optimize.ExactSolver` is its Python face (input checks,
result objects). Oracles (tests): ``tests/oracles/python_exact_qp.py``, the
same operations in the same order on Python floats (held equal bit for bit),
and the qpsolvers/Clarabel reference with the KKT checks.

Layouts: inputs ``X_*`` (14,), parameters ``P_*`` (18,), outputs ``O_*`` (11,);
status and active-bound codes as below. :func:`solve_step` takes eq. (16)'s
damping ``2 zeta sqrt(k_prev) xd``; :func:`solve_step_damped` a given damping
force ``D xd`` (3,). :func:`solve_many` runs the solve over rows of an (n, 14)
array in one call.
"""

from __future__ import annotations

import math

import numpy as np

from vicbench.kernels.jit import kernel

X_E = 0
X_XD = 3
X_FD = 6
X_KPREV = 9
X_T = 12
X_DT = 13
X_SIZE = 14

P_KMIN = 0
P_KMAX = 3
P_FMAX = 6
P_Q = 9
P_R = 12
P_EPS = 15
P_TMAX = 16
P_Z2 = 17
P_SIZE = 18

O_K = 0
O_STATUS = 3
O_ACTIVE = 4
O_TANK_ACTIVE = 7
O_ENERGY = 8
O_COST = 9
O_LAM = 10
O_SIZE = 11

OPTIMAL = 0
TANK_DEPLETED = 1
INFEASIBLE_RELAXED = 2

NONE = 0
K_MIN = 1
K_MAX = 2
F_MIN = 3
F_MAX = 4


@kernel
def _box(e: float, c: float, kmin: float, kmax: float, fmax: float, box: np.ndarray) -> bool:
    """``box = (lo, hi, lo_tag, hi_tag)`` of one axis; True when it had to be relaxed (empty)."""
    if e > 0.0:
        f_lo = (-fmax - c) / e
        f_hi = (fmax - c) / e
        lo_force = F_MIN
        hi_force = F_MAX
    elif e < 0.0:
        f_lo = (fmax - c) / e
        f_hi = (-fmax - c) / e
        lo_force = F_MAX
        hi_force = F_MIN
    else:
        box[0] = kmin
        box[1] = kmax
        box[2] = K_MIN
        box[3] = K_MAX
        return not abs(c) <= fmax
    if f_lo > kmin:
        lo = f_lo
        lo_tag = lo_force
    else:
        lo = kmin
        lo_tag = K_MIN
    if f_hi < kmax:
        hi = f_hi
        hi_tag = hi_force
    else:
        hi = kmax
        hi_tag = K_MAX
    if lo <= hi:
        box[0] = lo
        box[1] = hi
        box[2] = lo_tag
        box[3] = hi_tag
        return False
    if f_lo > kmax:
        box[0] = kmax
        box[1] = kmax
        box[2] = K_MAX
        box[3] = K_MAX
        return True
    box[0] = kmin
    box[1] = kmin
    box[2] = K_MIN
    box[3] = K_MIN
    return True


@kernel
def _events(u: float, s: float, lo: float, hi: float, a: float, ev_t: np.ndarray, ev_w: np.ndarray, n: int) -> tuple:
    """Append one axis' (lam, slope change) events at ``n``; return (new n, slope contribution at lam = 0+)."""
    if s > 0.0:
        t_end = (hi - u) / s
        t_start = (lo - u) / s
    elif s < 0.0:
        t_end = (lo - u) / s
        t_start = (hi - u) / s
    else:
        return n, 0.0
    if not t_end > 0.0:
        return n, 0.0
    w = a * s
    ev_t[n] = t_end
    ev_w[n] = -w
    n += 1
    if t_start > 0.0:
        ev_t[n] = t_start
        ev_w[n] = w
        return n + 1, 0.0
    return n, w


@kernel
def _clamp(w: float, lo: float, hi: float, lo_tag: float, hi_tag: float) -> tuple:
    if w > lo:
        if w < hi:
            return w, float(NONE)
        return hi, hi_tag
    return lo, lo_tag


@kernel
def solve_step(x: np.ndarray, par: np.ndarray, out: np.ndarray) -> None:
    """Solve one step: inputs ``x`` (``X_*``), parameters ``par`` (``P_*``) -> ``out`` (``O_*``).

    The damping term is eq. (16)'s, ``2 zeta sqrt(k_prev) xd``. Inputs must be finite with
    ``k_prev >= 0``, ``T >= 0``, ``dt > 0`` (the Python wrapper checks).
    """
    z2 = par[P_Z2]
    c0 = z2 * math.sqrt(x[X_KPREV]) * x[X_XD]
    c1 = z2 * math.sqrt(x[X_KPREV + 1]) * x[X_XD + 1]
    c2 = z2 * math.sqrt(x[X_KPREV + 2]) * x[X_XD + 2]
    _solve(x, c0, c1, c2, par, out)


@kernel
def solve_step_damped(x: np.ndarray, damping_force: np.ndarray, par: np.ndarray, out: np.ndarray) -> None:
    """:func:`solve_step` with the damping term given: ``damping_force`` (3,) = ``D xd`` [N] (finite)."""
    _solve(x, damping_force[0], damping_force[1], damping_force[2], par, out)


@kernel
def _solve(x: np.ndarray, c0: float, c1: float, c2: float, par: np.ndarray, out: np.ndarray) -> None:
    """The solve, given the damping force ``c`` of the interaction model."""
    e0, e1, e2 = x[X_E], x[X_E + 1], x[X_E + 2]
    v0, v1, v2 = x[X_XD], x[X_XD + 1], x[X_XD + 2]
    f0, f1, f2 = x[X_FD], x[X_FD + 1], x[X_FD + 2]
    tp = x[X_T]
    h = x[X_DT]
    kn0, kn1, kn2 = par[P_KMIN], par[P_KMIN + 1], par[P_KMIN + 2]
    kx0, kx1, kx2 = par[P_KMAX], par[P_KMAX + 1], par[P_KMAX + 2]
    fm0, fm1, fm2 = par[P_FMAX], par[P_FMAX + 1], par[P_FMAX + 2]
    q0, q1, q2 = par[P_Q], par[P_Q + 1], par[P_Q + 2]
    r0, r1, r2 = par[P_R], par[P_R + 1], par[P_R + 2]
    eps = par[P_EPS]
    sigma = 0.0 if tp >= par[P_TMAX] else 1.0
    t_base = tp + h * sigma * (c0 * v0 + c1 * v1 + c2 * v2)

    if not tp > eps:  # depleted tank: k = k_min, port closed
        y0 = kn0 * e0 + c0 - f0
        y1 = kn1 * e1 + c1 - f1
        y2 = kn2 * e2 + c2 - f2
        _write_kmin(par, out, TANK_DEPLETED, t_base, 0.5 * (q0 * y0 * y0 + q1 * y1 * y1 + q2 * y2 * y2))
        return

    pp0 = q0 * e0 * e0 + r0
    pp1 = q1 * e1 * e1 + r1
    pp2 = q2 * e2 * e2 + r2
    u0 = (r0 * kn0 - q0 * e0 * (c0 - f0)) / pp0
    u1 = (r1 * kn1 - q1 * e1 * (c1 - f1)) / pp1
    u2 = (r2 * kn2 - q2 * e2 * (c2 - f2)) / pp2
    k0, t0 = _clamp(u0, kn0, kx0, float(K_MIN), float(K_MAX))
    k1, t1 = _clamp(u1, kn1, kx1, float(K_MIN), float(K_MAX))
    k2, t2 = _clamp(u2, kn2, kx2, float(K_MIN), float(K_MAX))
    a0 = h * e0 * v0
    a1 = h * e1 * v1
    a2 = h * e2 * v2
    g0 = t_base - eps
    g = g0 + a0 * (k0 - kn0) + a1 * (k1 - kn1) + a2 * (k2 - kn2)
    w0 = k0 * e0 + c0
    w1 = k1 * e1 + c1
    w2 = k2 * e2 + c2
    lam = 0.0
    tank_active = False
    status = OPTIMAL
    if not (g >= 0.0 and -fm0 < w0 < fm0 and -fm1 < w1 < fm1 and -fm2 < w2 < fm2):
        b0 = np.empty(4)
        b1 = np.empty(4)
        b2 = np.empty(4)
        x0 = _box(e0, c0, kn0, kx0, fm0, b0)
        x1 = _box(e1, c1, kn1, kx1, fm1, b1)
        x2 = _box(e2, c2, kn2, kx2, fm2, b2)
        if x0 or x1 or x2:
            status = INFEASIBLE_RELAXED
        lo0, hi0 = b0[0], b0[1]
        lo1, hi1 = b1[0], b1[1]
        lo2, hi2 = b2[0], b2[1]
        k0, t0 = _clamp(u0, lo0, hi0, b0[2], b0[3])
        k1, t1 = _clamp(u1, lo1, hi1, b1[2], b1[3])
        k2, t2 = _clamp(u2, lo2, hi2, b2[2], b2[3])
        g = g0 + a0 * (k0 - kn0) + a1 * (k1 - kn1) + a2 * (k2 - kn2)
        if not g >= 0.0:
            s0 = a0 / pp0
            s1 = a1 / pp1
            s2 = a2 / pp2
            g_max = g0
            g_max += a0 * ((hi0 if s0 > 0.0 else lo0 if s0 < 0.0 else k0) - kn0)
            g_max += a1 * ((hi1 if s1 > 0.0 else lo1 if s1 < 0.0 else k1) - kn1)
            g_max += a2 * ((hi2 if s2 > 0.0 else lo2 if s2 < 0.0 else k2) - kn2)
            if not g_max >= 0.0:  # infeasible tank row: k = k_min keeps T_new = T_base > eps
                y0 = kn0 * e0 + c0 - f0
                y1 = kn1 * e1 + c1 - f1
                y2 = kn2 * e2 + c2 - f2
                cost = 0.5 * (q0 * y0 * y0 + q1 * y1 * y1 + q2 * y2 * y2)
                _write_kmin(par, out, INFEASIBLE_RELAXED, t_base, cost)
                return
            ev_t = np.empty(6)
            ev_w = np.empty(6)
            n, sl0 = _events(u0, s0, lo0, hi0, a0, ev_t, ev_w, 0)
            n, sl1 = _events(u1, s1, lo1, hi1, a1, ev_t, ev_w, n)
            slope = sl0 + sl1
            n, sl2 = _events(u2, s2, lo2, hi2, a2, ev_t, ev_w, n)
            slope += sl2
            for i in range(1, n):  # insertion sort by (lam, slope change), as Python sorts the tuples
                ti, wi = ev_t[i], ev_w[i]
                j = i - 1
                while j >= 0 and (ev_t[j] > ti or (ev_t[j] == ti and ev_w[j] > wi)):
                    ev_t[j + 1] = ev_t[j]
                    ev_w[j + 1] = ev_w[j]
                    j -= 1
                ev_t[j + 1] = ti
                ev_w[j + 1] = wi
            lam_c = 0.0
            g_c = g
            lam = ev_t[n - 1] if n > 0 else 0.0
            for i in range(n):
                t = ev_t[i]
                g_n = g_c + slope * (t - lam_c)
                if g_n >= 0.0:
                    lam = lam_c - g_c / slope
                    if lam > t:
                        lam = t
                    break
                g_c = g_n
                lam_c = t
                slope += ev_w[i]
            tank_active = True
            k0, t0 = _clamp(u0 + lam * s0, lo0, hi0, b0[2], b0[3])
            k1, t1 = _clamp(u1 + lam * s1, lo1, hi1, b1[2], b1[3])
            k2, t2 = _clamp(u2 + lam * s2, lo2, hi2, b2[2], b2[3])
        w0 = k0 * e0 + c0
        w1 = k1 * e1 + c1
        w2 = k2 * e2 + c2

    y0 = w0 - f0
    y1 = w1 - f1
    y2 = w2 - f2
    w0 = k0 - kn0
    w1 = k1 - kn1
    w2 = k2 - kn2
    out[O_K] = k0
    out[O_K + 1] = k1
    out[O_K + 2] = k2
    out[O_STATUS] = status
    out[O_ACTIVE] = t0
    out[O_ACTIVE + 1] = t1
    out[O_ACTIVE + 2] = t2
    out[O_TANK_ACTIVE] = 1.0 if tank_active else 0.0
    out[O_ENERGY] = t_base + (a0 * w0 + a1 * w1 + a2 * w2)
    out[O_COST] = 0.5 * (q0 * y0 * y0 + q1 * y1 * y1 + q2 * y2 * y2 + r0 * w0 * w0 + r1 * w1 * w1 + r2 * w2 * w2)
    out[O_LAM] = lam


@kernel
def _write_kmin(par: np.ndarray, out: np.ndarray, status: int, energy: float, cost: float) -> None:
    for i in range(3):
        out[O_K + i] = par[P_KMIN + i]
        out[O_ACTIVE + i] = K_MIN
    out[O_STATUS] = status
    out[O_TANK_ACTIVE] = 0.0
    out[O_ENERGY] = energy
    out[O_COST] = cost
    out[O_LAM] = 0.0


@kernel
def solve_many(xs: np.ndarray, par: np.ndarray, outs: np.ndarray) -> None:
    """:func:`solve_step` on every row of ``xs`` (n, 14) into ``outs`` (n, 11)."""
    for i in range(xs.shape[0]):
        solve_step(xs[i], par, outs[i])
