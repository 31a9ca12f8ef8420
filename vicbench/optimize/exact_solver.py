"""Exact structured solver of the N = 1 stiffness QP (eq. 17): the compiled kernel behind a checked interface.

Algorithm (see :mod:`vicbench.optimize.problem` for the notation)
-----------------------------------------------------------------
Each axis is a 1-D strictly convex quadratic ``0.5 P_j k_j^2 + q_j k_j`` on the
box ``[lo_j, hi_j]`` (stiffness and force bounds; the force is affine in
``k_j``). The only coupling is the tank row
``g(k) = T_base - eps + sum_j a_j (k_j - k_min_j) >= 0`` with ``a_j = dt e_j xd_j``.

With multiplier ``lam >= 0`` on the tank row, stationarity of the Lagrangian
gives each axis in closed form::

    k_j(lam) = clamp(u_j + lam * s_j, lo_j, hi_j),   u_j = -q_j / P_j,  s_j = a_j / P_j

so ``g(k(lam))`` is continuous, piecewise linear and nondecreasing in ``lam``
(slope ``sum_{free j} a_j^2 / P_j >= 0``), with at most 6 breakpoints
``(lo_j - u_j)/s_j``, ``(hi_j - u_j)/s_j``. Hence:

1. ``lam = 0``: if ``g(k(0)) >= 0`` the tank row is inactive and ``k(0)`` is optimal.
2. Otherwise ``lam > 0`` with ``g(k(lam)) = 0`` (complementary slackness). The
   largest value of ``g`` over the boxes is ``g(k(inf))``; if it is negative the
   row is infeasible (defined answer: ``k = k_min``). Else the root lies on one
   linear segment between consecutive breakpoints: walk the sorted breakpoints,
   tracking ``g`` and its slope, until ``g >= 0`` and solve that linear piece,
   which is exact (no bisection tolerance).

The KKT conditions of this convex QP then hold with the box multipliers read off
the clamps, so ``k(lam)`` is the unique global optimum.

Fast path: the minimiser over the stiffness bounds alone is computed first; if
it meets the force bounds strictly and the tank row, it is also the minimiser
over the smaller feasible set and the boxes are never built.

The algorithm runs compiled (:mod:`vicbench.kernels.exact_qp`), and only there:
:meth:`ExactSolver.solve` (what the OS policy calls each decision) checks and
packs its inputs, runs the kernel once and wraps its output in a
:class:`~vicbench.optimize.result.StiffnessQPResult`; ``experiments/bench_qp.py``
times exactly that call. :meth:`ExactSolver.solve_many` runs the kernel over many
packed instances in one call; :meth:`ExactSolver.solve_packed` is one kernel call
on a packed instance, for loops that keep their inputs in an array. Oracles
(tests): the same algorithm on Python floats (``tests/oracles/python_exact_qp.py``,
bit for bit), qpsolvers/Clarabel and the KKT conditions.

Numerical guarantees: for any finite input, ``k`` lies within
``[k_min, k_max]`` (a NaN from float overflow clamps to the lower bound); the
tank row holds up to floating-point rounding (``T_new >= eps - ~1e-15 T``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vicbench.errors import ConfigError, NotImplementedModeError
from vicbench.kernels.tiers import kernels
from vicbench.optimize.inputs import step_floats, validate_step_inputs, validate_vec3, validate_window_inputs
from vicbench.optimize.params import StiffnessQPParams
from vicbench.optimize.result import ActiveBound, HorizonResult, SolveStatus, StiffnessQPResult

_kern = kernels("exact_qp")

__all__ = ["ExactSolver"]

_Result = StiffnessQPResult
_new = tuple.__new__  # builds the NamedTuple without its Python-level __new__
_STATUSES: tuple[SolveStatus, ...] = (
    SolveStatus.OPTIMAL,
    SolveStatus.TANK_DEPLETED,
    SolveStatus.INFEASIBLE_RELAXED,
)
"""Result status by the kernel's status code (``kernels.exact_qp.OPTIMAL`` ...)."""
_TAGS: tuple[ActiveBound, ...] = (
    ActiveBound.NONE,
    ActiveBound.K_MIN,
    ActiveBound.K_MAX,
    ActiveBound.F_MIN,
    ActiveBound.F_MAX,
)
"""Active bound by the kernel's code (``kernels.exact_qp.NONE`` ...)."""


class ExactSolver:
    """Exact solver of eq. (17) with N = 1 (registry name ``"exact"``).

    Args:
        params: QP parameters; ``None`` uses the paper defaults.

    Example::

        solver = ExactSolver(StiffnessQPParams())
        res = solver.solve(e=(0, 0, 0.01), xd=(0, 0, 0), F_d=(0, 0, 10),
                           k_prev=(200, 200, 200), T_prev=0.5, dt=1e-3)
        res.k, res.status, res.energy
    """

    name: str = "exact"

    __slots__ = ("_c", "_out", "_packed_params", "_x", "params")

    def __init__(self, params: StiffnessQPParams | None = None) -> None:
        p = StiffnessQPParams() if params is None else params
        self.params: StiffnessQPParams = p
        t_max = math.inf if p.T_max is None else p.T_max
        flat = (*p.k_min, *p.k_max, *p.F_max, *p.Q, *p.R, p.eps, t_max, 2.0 * p.damping_ratio)
        self._packed_params = np.array(flat, dtype=np.float64)
        self._x = np.empty(_kern.X_SIZE)
        self._c = np.empty(3)
        self._out = np.empty(_kern.O_SIZE)

    def __repr__(self) -> str:
        return f"ExactSolver(params={self.params!r})"

    def solve(
        self, e: Any, xd: Any, F_d: Any, k_prev: Any, T_prev: float, dt: float, *, damping_force: Any | None = None
    ) -> StiffnessQPResult:
        """Solve one step of eq. (17).

        Args:
            e: pose error ``x - x_d`` [m], 3 values (tuple, list or ndarray).
            xd: end-effector velocity [m/s], 3 values.
            F_d: desired interaction force [N], 3 values.
            k_prev: previous stiffness [N/m], 3 values >= 0 (damping, eq. 16).
            T_prev: tank energy before the step [J], >= 0.
            dt: control period [s], > 0.
            damping_force: the interaction model's damping term ``D xd`` [N], 3 values, replacing eq. (16)'s
                ``2 zeta sqrt(k_prev) xd`` (e.g. the full damping matrix the controller applied times the
                velocity, ``obs["damping_force_prev"]``); the tank row's dissipation is then
                ``sum_j (D xd)_j xd_j = xd^T D xd``.

        Returns:
            :class:`StiffnessQPResult`; never raises on a valid input.

        Raises:
            ConfigError: NaN/inf or out-of-range input, naming it.
        """
        # ---- read inputs (checked Python floats; a bad one raises ConfigError naming it)
        x = self._x
        x[:] = step_floats(e, xd, F_d, k_prev, T_prev, dt)
        out = self._out
        if damping_force is None:
            _kern.solve_step(x, self._packed_params, out)
        else:
            self._c[:] = validate_vec3("damping_force", damping_force)
            _kern.solve_step_damped(x, self._c, self._packed_params, out)
        k0, k1, k2, st, a0, a1, a2, ta, energy, cost, lam = out.tolist()
        active = (_TAGS[int(a0)], _TAGS[int(a1)], _TAGS[int(a2)])
        return _new(_Result, ((k0, k1, k2), _STATUSES[int(st)], active, ta != 0.0, energy, cost, lam, "exact"))

    def solve_packed(self, x: np.ndarray, out: np.ndarray) -> None:
        """One compiled solve: ``x`` (14,) = ``[e, xd, F_d, k_prev, T_prev, dt]``, result into ``out`` (11,).

        ``out`` = ``[k (3), status code, active codes (3), tank_active, energy, cost, tank_multiplier]``
        (codes: :mod:`vicbench.kernels.exact_qp`). No input validation: ``x`` must hold what
        :meth:`solve` accepts (finite, ``k_prev >= 0``, ``T_prev >= 0``, ``dt > 0``).
        """
        _kern.solve_step(x, self._packed_params, out)

    def solve_many(self, x: Any) -> np.ndarray:
        """Solve every row of ``x`` (n, 14) (packed as in :meth:`solve_packed`); returns (n, 11).

        Raises:
            ConfigError: wrong shape, or a row :meth:`solve` would reject (the first one is named).
        """
        xs = np.ascontiguousarray(x, dtype=np.float64)
        if xs.ndim != 2 or xs.shape[1] != _kern.X_SIZE:
            raise ConfigError(f"x: expected shape (n, {_kern.X_SIZE}) of packed step inputs, got {xs.shape}")
        bad = ~np.isfinite(xs).all(axis=1)
        bad |= (xs[:, _kern.X_KPREV : _kern.X_KPREV + 3] < 0.0).any(axis=1)
        bad |= (xs[:, _kern.X_T] < 0.0) | ~(xs[:, _kern.X_DT] > 0.0)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            r = xs[i]
            try:
                validate_step_inputs(r[0:3], r[3:6], r[6:9], r[9:12], r[12], r[13])
            except ConfigError as exc:
                raise ConfigError(f"x[{i}]: {exc}") from None
        outs = np.empty((xs.shape[0], _kern.O_SIZE))
        _kern.solve_many(xs, self._packed_params, outs)
        return outs

    def solve_horizon(self, e: Any, xd: Any, F_d: Any, k_prev: Any, T_prev: float, dt: float) -> HorizonResult:
        """N-step form (eq. 7): only N = 1 is supported by the exact solver.

        Raises:
            NotImplementedModeError: for N > 1 (use ``make_solver("qpsolvers")``).
        """
        e_w, xd_w, fd_w, kp, t_prev, dt_f = validate_window_inputs(e, xd, F_d, k_prev, T_prev, dt)
        n = int(e_w.shape[0])
        if n != 1:
            raise NotImplementedModeError(
                f"solver 'exact': horizon N={n} is not implemented (the exact solver handles N = 1 only); "
                "use make_solver('qpsolvers') for N > 1"
            )
        r = self.solve(e_w[0].tolist(), xd_w[0].tolist(), fd_w[0].tolist(), kp, t_prev, dt_f)
        return HorizonResult(
            k=np.array([r.k]),
            status=r.status,
            active=(r.active,),
            tank_active=np.array([r.tank_active]),
            energy=np.array([r.energy]),
            cost=r.cost,
            solver=self.name,
        )
