"""Reference solver: the stiffness QP handed to any installed :mod:`qpsolvers` backend.

The same problem as the exact solver (built by :mod:`vicbench.optimize.problem`,
for N = 1 and N >= 1) is given to a
generic QP solver: force bounds and tank rows as ``G k <= h`` rows, stiffness
bounds as ``lb <= k <= ub``, rescaled by :func:`precondition` (same problem,
better numbers). The no-QP cases (depleted tank, infeasible tank row) and the
force relaxation are decided analytically first, with the same rules as the
exact solver, so both return the same defined answer. This path does not
exploit the problem's structure, which is what makes it a reference; it is
also the only one for horizons N > 1.

Tolerances are pinned (:data:`DEFAULT_BACKEND_OPTIONS`): at default tolerances
interior-point/ADMM backends are not exact on this QP (docs/design.md sec. 4:
Clarabel off by up to 0.3 N/m, OSQP by up to 100 N/m near k = 1000 N/m).
Measured here, after :func:`precondition`: Clarabel with gap tolerances 1e-12
is still off by up to ~3e-6 relative on degenerate instances (``e_j = 0`` puts
the unconstrained minimiser exactly on ``k_min``, where an interior-point
method converges like the square root of its gap); gap 1e-15 / feasibility
1e-12, accepting Clarabel's ``AlmostSolved`` at reduced tolerances 1e-12,
brings it to <~4e-7 relative on every instance tried. The returned ``k`` is
clipped to ``[k_min, k_max]`` (removing the backend's ~1e-12 bound violations).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np

from vicbench.errors import BackendFailureError, ConfigError
from vicbench.optimize.params import StiffnessQPParams
from vicbench.optimize.problem import HorizonProblem, QPMatrices, StepProblem, build_horizon_problem, build_step_problem
from vicbench.optimize.result import HorizonResult, SolveStatus, StiffnessQPResult

__all__ = [
    "DEFAULT_BACKEND_OPTIONS",
    "PreconditionedQP",
    "QpsolversSolver",
    "installed_backends",
    "precondition",
]

DEFAULT_BACKEND_OPTIONS: Mapping[str, Mapping[str, Any]] = MappingProxyType(
    {
        "clarabel": MappingProxyType(
            {
                "tol_gap_abs": 1e-15,
                "tol_gap_rel": 1e-15,
                "tol_feas": 1e-12,
                "reduced_tol_gap_abs": 1e-12,
                "reduced_tol_gap_rel": 1e-12,
                "reduced_tol_feas": 1e-12,
                "max_iter": 300,
            }
        ),
        "osqp": MappingProxyType({"eps_abs": 1e-10, "eps_rel": 1e-10, "polishing": True, "max_iter": 200000}),
        "proxqp": MappingProxyType({"eps_abs": 1e-10, "eps_rel": 0.0}),
        "piqp": MappingProxyType(
            {"eps_abs": 1e-12, "eps_rel": 1e-14, "eps_duality_gap_abs": 1e-12, "eps_duality_gap_rel": 1e-14}
        ),
        "qpalm": MappingProxyType({"eps_abs": 1e-12, "eps_rel": 1e-12}),
        "highs": MappingProxyType({"log_to_console": False}),
        "daqp": MappingProxyType({}),
        "quadprog": MappingProxyType({}),
    }
)
"""Tolerances pinned per backend. Measured agreement with the exact optimum, max |k - k_exact| on 3000
realistic instances (``experiments/bench_qp.py``): quadprog, daqp ~5e-13 N/m (active-set: exact to
rounding); qpalm ~2e-9 N/m (but ~0.1 % iteration-limit failures); clarabel ~3e-8 N/m (up to ~4e-7
relative on degenerate instances); osqp ~7e-8 N/m; piqp ~7e-5 N/m; proxqp ~8e-3 N/m; highs ~5e-2 N/m.
proxqp also reports primal infeasibility on ~1 % of feasible force-relaxed instances: do not use it as a
reference."""

INSTALL_HINT = (
    "install a backend with `pip install qpsolvers[open_source_solvers]` or its own package "
    "(e.g. `pip install clarabel`, `pip install osqp`, `pip install daqp`)"
)


def installed_backends() -> list[str]:
    """Names of the qpsolvers backends importable in this environment (sorted)."""
    import qpsolvers

    return sorted(qpsolvers.available_solvers)


@dataclass(frozen=True, eq=False)
class PreconditionedQP:
    """A :class:`QPMatrices` with fixed variables substituted out, in scaled variables and rows.

    Free variables ``x[free] = x0[free] + S * y``, fixed ones ``x = x0``. ``G``
    keeps the rows listed in ``g_rows`` (indices into the original ``G``); the
    multiplier of original row ``g_rows[i]`` in natural units is
    ``obj_scale * z[i] / row_scale[i]``.
    """

    P: np.ndarray
    q: np.ndarray
    G: np.ndarray
    h: np.ndarray
    A: np.ndarray
    b: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    x0: np.ndarray
    S: np.ndarray
    free: np.ndarray
    g_rows: np.ndarray
    row_scale: np.ndarray
    obj_scale: float

    def x_from(self, y: np.ndarray) -> np.ndarray:
        """Map a solution ``y`` of the scaled problem back to ``x`` (natural units)."""
        x = self.x0.copy()
        x[self.free] += self.S * np.asarray(y, dtype=np.float64)
        return x


def _row_scale(M: np.ndarray) -> np.ndarray:
    if M.shape[0] == 0:
        return np.ones(0)
    r = np.max(np.abs(M), axis=1)
    return np.where(r > 0.0, r, 1.0)


def precondition(m: QPMatrices) -> PreconditionedQP:
    """Rewrite a stiffness QP so that generic solvers reach ~1e-12 tolerances. Same problem, better numbers:

    * variables with ``lb == ub`` (force-relaxed axes, or ``k_min == k_max``) are
      substituted out, and rows left without a free variable are dropped (their
      feasibility was decided analytically); a fixed variable kept next to an
      equal pair of bounds is degenerate for interior-point and proximal solvers;
    * free variables ``y = (x - lb) / (ub - lb)`` in ``[0, 1]`` (stiffness
      200-1000 N/m otherwise meets tank-row coefficients ``dt e xd ~ 1e-6``);
    * every constraint row scaled to unit max-abs coefficient;
    * the objective divided by its smallest curvature ``min_j P'_jj`` (so every
      axis has curvature >= 1: an axis whose unconstrained minimiser sits
      exactly on a bound, e.g. ``e_j = 0``, is only resolved to about
      ``sqrt(gap / curvature)`` by an interior-point method).

    Without this, Clarabel at 1e-12 tolerances stops with ``InsufficientProgress``
    on a few % of realistic instances, and at 1e-9 it is off by up to ~5e-3 N/m.
    """
    x0 = m.lb.astype(np.float64, copy=True)
    free = m.ub > m.lb
    S = (m.ub - m.lb)[free]
    P = S[:, None] * m.P[np.ix_(free, free)] * S[None, :]
    q = S * (m.q + m.P @ x0)[free]
    G = m.G[:, free] * S[None, :]
    h = m.h - m.G @ x0
    A = m.A[:, free] * S[None, :]
    b = m.b - m.A @ x0
    keep_g = np.flatnonzero(np.any(G != 0.0, axis=1))
    keep_a = np.any(A != 0.0, axis=1)
    G, h, A, b = G[keep_g], h[keep_g], A[keep_a], b[keep_a]
    rg = _row_scale(G)
    ra = _row_scale(A)
    diag = np.diag(P)
    obj = float(np.min(diag)) if diag.size else 1.0
    obj = obj if obj > 0.0 and math.isfinite(obj) else 1.0
    n = int(S.size)
    return PreconditionedQP(
        P / obj,
        q / obj,
        G / rg[:, None],
        h / rg,
        A / ra[:, None],
        b / ra,
        np.zeros(n),
        np.ones(n),
        x0,
        S,
        free,
        keep_g,
        rg,
        obj,
    )


class QpsolversSolver:
    """Stiffness QP through ``qpsolvers.solve_problem`` (registry name ``"qpsolvers"`` or ``"qpsolvers:<backend>"``).

    Args:
        params: QP parameters; ``None`` uses the paper defaults.
        backend: qpsolvers backend name (default ``"clarabel"``).
        options: backend settings overriding :data:`DEFAULT_BACKEND_OPTIONS`.
        active_rtol: relative tolerance used to report active bounds / tank row.
        on_failure: ``"raise"`` (default) raises :class:`BackendFailureError` when the
            backend returns nothing on a feasible problem; ``"k_min"`` returns
            ``k = k_min`` with status ``infeasible_relaxed`` instead.

    Raises:
        ConfigError: unknown or uninstalled backend (listing the installed ones).
    """

    __slots__ = ("_on_failure", "active_rtol", "backend", "name", "options", "params")

    def __init__(
        self,
        params: StiffnessQPParams | None = None,
        *,
        backend: str = "clarabel",
        options: Mapping[str, Any] | None = None,
        active_rtol: float = 1e-7,
        on_failure: str = "raise",
    ) -> None:
        installed = installed_backends()
        if backend not in installed:
            raise ConfigError(
                f"backend: qpsolvers backend {backend!r} is not installed; installed backends: "
                f"{', '.join(installed) or '(none)'}; {INSTALL_HINT}"
            )
        if on_failure not in ("raise", "k_min"):
            raise ConfigError(f"on_failure: expected 'raise' or 'k_min', got {on_failure!r}")
        self.params: StiffnessQPParams = StiffnessQPParams() if params is None else params
        self.backend: str = backend
        self.options: dict[str, Any] = {**DEFAULT_BACKEND_OPTIONS.get(backend, {}), **dict(options or {})}
        self.active_rtol: float = float(active_rtol)
        self.name: str = f"qpsolvers:{backend}"
        self._on_failure = on_failure

    def __repr__(self) -> str:
        return f"QpsolversSolver(backend={self.backend!r}, options={self.options!r})"

    def solve_matrices(self, m: QPMatrices) -> tuple[np.ndarray, float] | None:
        """Solve a :class:`QPMatrices` with the backend; return ``(x, tank multiplier)`` or ``None``.

        The problem is preconditioned before it is handed over (see
        :func:`precondition`); ``x`` is mapped back to stiffness [N/m]. The
        multiplier is that of the last tank row in natural units (``nan`` if the
        backend gives no duals, ``0.0`` if there is no tank row).
        """
        import qpsolvers
        import scipy.sparse as sps  # here, not at import: the environments import this package without it

        pc = precondition(m)
        if pc.S.size == 0:  # every variable fixed: nothing left to optimise
            return pc.x0.copy(), 0.0
        sparse = self.backend not in qpsolvers.dense_solvers
        mat = sps.csc_matrix if sparse else np.asarray
        has_g = pc.G.shape[0] > 0
        has_a = pc.A.shape[0] > 0
        problem = qpsolvers.Problem(
            mat(pc.P),
            pc.q,
            mat(pc.G) if has_g else None,
            pc.h if has_g else None,
            mat(pc.A) if has_a else None,
            pc.b if has_a else None,
            pc.lb,
            pc.ub,
        )
        try:
            sol = qpsolvers.solve_problem(problem, solver=self.backend, **self.options)
        except Exception:  # a backend error on a feasible problem is a backend failure
            return None
        if sol.x is None or not np.all(np.isfinite(sol.x)) or not (sol.found or self._almost_solved(sol)):
            return None
        x = pc.x_from(sol.x)
        lam = 0.0
        if m.tank_rows:
            where = np.flatnonzero(pc.g_rows == m.tank_rows[-1])
            z = sol.z
            if where.size:  # else the row was dropped (no free variable): its multiplier is 0
                i = int(where[0])
                lam = float(pc.obj_scale * z[i] / pc.row_scale[i]) if z is not None and len(z) > i else math.nan
        return x, lam

    def _almost_solved(self, sol: Any) -> bool:
        # Clarabel stops with AlmostSolved when it meets the reduced tolerances (pinned to 1e-12 above)
        # but stalls before the 1e-15 gap target: typical at degenerate bounds (e_j = 0 gives an
        # unconstrained minimiser exactly at k_min). Such an iterate is as accurate as a 1e-12 solve.
        if self.backend != "clarabel":
            return False
        status = (sol.extras or {}).get("status")
        return status is not None and str(status) == "AlmostSolved"

    def _failure(self, what: str) -> None:
        if self._on_failure == "raise":
            raise BackendFailureError(f"qpsolvers backend {self.backend!r} found no solution for a feasible {what}")

    def solve_problem(self, prob: StepProblem) -> StiffnessQPResult:
        """Solve an already built :class:`StepProblem`."""
        if prob.depleted or prob.tank_infeasible:
            return prob.prescribed_result(self.name)
        m = prob.matrices()
        out = self.solve_matrices(m)
        if out is None:
            self._failure("stiffness QP")
            return prob.prescribed_result(self.name)._replace(status=SolveStatus.INFEASIBLE_RELAXED)
        x, lam = out
        p = self.params
        k = np.clip(x, np.array(p.k_min), np.array(p.k_max))
        energy = prob.energy(k)
        tol_t = self.active_rtol * max(1.0, abs(prob.T_prev))
        tank_active = bool(m.tank_rows) and abs(energy - p.eps) <= tol_t
        k0, k1, k2 = k.tolist()
        return StiffnessQPResult(
            (k0, k1, k2),
            prob.status_if_solved,
            prob.classify(k, rtol=self.active_rtol),
            tank_active,
            energy,
            prob.cost(k),
            (max(lam, 0.0) if tank_active else 0.0) if not math.isnan(lam) else lam,
            self.name,
        )

    def solve(
        self, e: Any, xd: Any, F_d: Any, k_prev: Any, T_prev: float, dt: float, *, damping_force: Any | None = None
    ) -> StiffnessQPResult:
        """Solve one step of eq. (17); arguments and result as :meth:`ExactSolver.solve`."""
        return self.solve_problem(
            build_step_problem(self.params, e, xd, F_d, k_prev, T_prev, dt, damping_force=damping_force)
        )

    def solve_horizon(self, e: Any, xd: Any, F_d: Any, k_prev: Any, T_prev: float, dt: float) -> HorizonResult:
        """Solve the N-step window QP (eq. 7); see :mod:`vicbench.optimize.problem`.

        Args:
            e, xd, F_d: predictions over the window, shape (N, 3) [m, m/s, N].
            k_prev: stiffness before the window [N/m].
            T_prev: tank energy before the window [J].
            dt: step length [s].
        """
        prob = build_horizon_problem(self.params, e, xd, F_d, k_prev, T_prev, dt)
        return self.solve_horizon_problem(prob)

    def solve_horizon_problem(self, prob: HorizonProblem) -> HorizonResult:
        """Solve an already built :class:`HorizonProblem`."""
        if prob.depleted or prob.tank_infeasible:
            return prob.prescribed_result(self.name)
        m = prob.matrices()
        out = self.solve_matrices(m)
        if out is None:
            self._failure("horizon QP")
            return dataclasses.replace(prob.prescribed_result(self.name), status=SolveStatus.INFEASIBLE_RELAXED)
        x, _ = out
        p = self.params
        n = prob.horizon
        k = np.clip(x.reshape(n, 3), np.array(p.k_min), np.array(p.k_max))
        energy = prob.energies(k)
        tol_t = self.active_rtol * max(1.0, abs(prob.T_prev))
        tank_active = np.abs(energy - p.eps) <= tol_t
        return HorizonResult(
            k=k,
            status=prob.status_if_solved,
            active=prob.classify(k, rtol=self.active_rtol),
            tank_active=tank_active,
            energy=energy,
            cost=prob.cost(k),
            solver=self.name,
        )
