"""The N-step horizon stiffness QP (eq. 7) with the energy tank propagated over the window.

Over a window of N steps ``i = 1..N`` the inputs ``e_i``, ``xd_i``, ``F_d_i``
are given predictions (e.g. from GMR); the variables are ``k_1..k_N`` (3N
values, ordered step-major: ``x = [k_1x, k_1y, k_1z, k_2x, ...]``)::

    min  0.5 * sum_i [ ||F_i(k_i) - F_d_i||_Q^2 + ||k_i - k_min||_R^2 ]
    s.t. k_min <= k_i <= k_max,   -F_max <= F_i(k_i) <= F_max,
         T_i = T_prev + dt * sum_{l <= i} [ sigma xd_l^T D xd_l + sum_j (k_lj - k_min_j) e_lj xd_lj ] >= eps
         for every i = 1..N

with ``F_i(k_i) = k_i e_i + d xd_i``.

Modelling choices (documented deviations from a literal reading):

* **Damping** ``d = 2 zeta sqrt(k_prev)`` from the stiffness *before* the
  window, for every step. Using the previous step's variable
  (``d_i = 2 zeta sqrt(k_{i-1})``) would make the problem non-quadratic; its
  linearisation changes the N = 1 problem, while this choice reduces exactly to
  eq. (17) for N = 1 (the paper's own reason for eq. 16).
* **Switches frozen at T_prev**: ``sigma = sigma(T_prev)`` over the window, and
  the port is taken open at every step (the problem is only solved when
  ``T_prev > eps``). The predicted energies equal those of the true tank
  (:class:`~vicbench.optimize.tank.EnergyTank`) as long as the tank stays
  strictly above ``eps`` and below ``T_max``; a step that ends exactly on the
  floor closes the true port for the next step (eq. 12), after which the
  window's later energies are predictions only. The first step, which a
  receding-horizon controller applies, is always exact.
* The tank rows are cumulative: row ``i`` depends on ``k_1..k_i``.
* Depleted tank, force relaxation and infeasible tank rows follow the N = 1
  rules of :mod:`vicbench.optimize.problem` step by step; if any tank row is
  infeasible over the (relaxed) boxes, ``k_i = k_min`` for the whole window.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from vicbench.optimize.inputs import validate_window_inputs
from vicbench.optimize.params import StiffnessQPParams, Vec3
from vicbench.optimize.problem import AxisBox, QPMatrices, axis_box, force_rows, stack_rows
from vicbench.optimize.result import ActiveBound, HorizonResult, SolveStatus

__all__ = ["HorizonProblem", "build_horizon_problem"]


@dataclass(frozen=True, eq=False)
class HorizonProblem:
    """A validated, expanded N-step instance of eq. (7) with cumulative tank rows.

    Attributes:
        params: QP parameters.
        e, xd, F_d: predictions over the window, shape (N, 3) [m, m/s, N].
        k_prev: stiffness before the window [N/m].
        T_prev: tank energy before the window [J].
        dt: step length [s].
        d: damping (3,) [N s/m] used for every step.
        c: damping forces ``d * xd_i``, shape (N, 3) [N].
        sigma: dissipation switch at ``T_prev``.
        T_base: shape (N,), energy after step i at ``k = k_min`` for all steps [J].
        a: shape (N, 3), tank coefficients ``dt e_i xd_i``.
        boxes: per step, per axis :class:`AxisBox`.
        depleted: ``T_prev <= eps``.
        tank_infeasible: some tank row cannot be met over the boxes.
    """

    params: StiffnessQPParams
    e: np.ndarray
    xd: np.ndarray
    F_d: np.ndarray
    k_prev: Vec3
    T_prev: float
    dt: float
    d: np.ndarray
    c: np.ndarray
    sigma: int
    T_base: np.ndarray
    a: np.ndarray
    boxes: tuple[tuple[AxisBox, AxisBox, AxisBox], ...]
    depleted: bool
    tank_infeasible: bool

    @property
    def horizon(self) -> int:
        """Number of steps N."""
        return int(self.e.shape[0])

    @property
    def force_relaxed(self) -> bool:
        """``True`` when a force bound was relaxed at some step/axis."""
        return any(b.force_infeasible for row in self.boxes for b in row)

    @property
    def status_if_solved(self) -> SolveStatus:
        """Status a solver reports for this window."""
        return SolveStatus.of(
            depleted=self.depleted, tank_infeasible=self.tank_infeasible, force_relaxed=self.force_relaxed
        )

    def _k(self, k: Any) -> np.ndarray:
        return np.asarray(k, dtype=np.float64).reshape(self.horizon, 3)

    def force(self, k: Any) -> np.ndarray:
        """Model forces ``F_i(k_i)``, shape (N, 3) [N]."""
        out: np.ndarray = self._k(k) * self.e + self.c
        return out

    def cost(self, k: Any) -> float:
        """Total objective over the window."""
        kk = self._k(k)
        r_f = self.force(kk) - self.F_d
        r_k = kk - np.array(self.params.k_min)
        q = np.array(self.params.Q)
        r = np.array(self.params.R)
        return float(0.5 * (np.sum(q * r_f * r_f) + np.sum(r * r_k * r_k)))

    def energies(self, k: Any) -> np.ndarray:
        """Predicted tank energy after each step, shape (N,) [J] (port closed if depleted)."""
        if self.depleted:
            return self.T_base.copy()
        kk = self._k(k)
        out: np.ndarray = self.T_base + np.cumsum(np.sum(self.a * (kk - np.array(self.params.k_min)), axis=1))
        return out

    def classify(self, k: Any, *, rtol: float = 1e-7) -> tuple[tuple[ActiveBound, ActiveBound, ActiveBound], ...]:
        """Per step, per axis active bound at ``k`` (relative tolerance ``rtol``)."""
        p = self.params
        kk = self._k(k)
        f = self.force(kk)
        out = []
        for i in range(self.horizon):
            row: list[ActiveBound] = []
            for j in range(3):
                kj = float(kk[i, j])
                tol_k = rtol * max(1.0, abs(p.k_max[j]))
                tol_f = rtol * max(1.0, p.F_max[j])
                if abs(kj - p.k_min[j]) <= tol_k:
                    row.append(ActiveBound.K_MIN)
                elif abs(kj - p.k_max[j]) <= tol_k:
                    row.append(ActiveBound.K_MAX)
                elif self.e[i, j] != 0.0 and abs(f[i, j] + p.F_max[j]) <= tol_f:
                    row.append(ActiveBound.F_MIN)
                elif self.e[i, j] != 0.0 and abs(f[i, j] - p.F_max[j]) <= tol_f:
                    row.append(ActiveBound.F_MAX)
                else:
                    row.append(ActiveBound.NONE)
            out.append((row[0], row[1], row[2]))
        return tuple(out)

    def prescribed_result(self, solver: str) -> HorizonResult:
        """Result for the no-QP cases (depleted tank, infeasible tank rows): ``k_i = k_min``."""
        n = self.horizon
        k = np.tile(np.array(self.params.k_min), (n, 1))
        kmin = ActiveBound.K_MIN
        return HorizonResult(
            k=k,
            status=self.status_if_solved,
            active=tuple((kmin, kmin, kmin) for _ in range(n)),
            tank_active=np.zeros(n, dtype=bool),
            energy=self.energies(k),
            cost=self.cost(k),
            solver=solver,
        )

    def matrices(self, *, drop_redundant: bool = True) -> QPMatrices:
        """The window QP for a generic solver (3N variables, step-major), built as in N = 1
        (see :meth:`StepProblem.matrices` for ``drop_redundant``)."""
        p = self.params
        n = self.horizon
        nv = 3 * n
        P_diag = (np.array(p.Q) * self.e * self.e + np.array(p.R)).reshape(nv)
        q = (np.array(p.Q) * self.e * (self.c - self.F_d) - np.array(p.R) * np.array(p.k_min)).reshape(nv)
        const = 0.5 * float(
            np.sum(np.array(p.Q) * (self.c - self.F_d) ** 2) + n * np.sum(np.array(p.R) * np.array(p.k_min) ** 2)
        )
        lb = np.tile(np.array(p.k_min), n)
        ub = np.tile(np.array(p.k_max), n)
        rows: list[np.ndarray] = []
        rhs: list[float] = []
        for i in range(n):
            for j in range(3):
                col = 3 * i + j
                box = self.boxes[i][j]
                e_ij = float(self.e[i, j])
                if box.force_infeasible:
                    if e_ij != 0.0:
                        lb[col] = ub[col] = box.lo
                    continue
                c_ij = float(self.c[i, j])
                for row, r in force_rows(e_ij, c_ij, p.F_max[j], p.k_min[j], p.k_max[j], col, nv, drop_redundant):
                    rows.append(row)
                    rhs.append(r)
        tank_rows: list[int] = []
        a_flat = self.a.reshape(nv)
        kmin_flat = np.tile(np.array(p.k_min), n)
        for i in range(n):
            coeff = np.zeros(nv)
            coeff[: 3 * (i + 1)] = a_flat[: 3 * (i + 1)]
            if not np.any(coeff != 0.0):
                continue  # row independent of k: T_base_i > eps holds (T_base is nondecreasing)
            g_min = float(self.T_base[i]) - p.eps + float(np.sum(np.minimum(coeff * (ub - lb), 0.0)))
            if drop_redundant and g_min >= 0.0:
                continue  # cannot bind anywhere in the stiffness box
            tank_rows.append(len(rows))
            rows.append(-coeff)
            rhs.append(float(self.T_base[i]) - p.eps - float(coeff @ kmin_flat))
        G, h = stack_rows(rows, rhs, nv)
        A, b = np.zeros((0, nv)), np.zeros(0)
        return QPMatrices(np.diag(P_diag), q, G, h, A, b, lb, ub, const, tuple(tank_rows))


def build_horizon_problem(
    params: StiffnessQPParams, e: Any, xd: Any, F_d: Any, k_prev: Any, T_prev: Any, dt: Any
) -> HorizonProblem:
    """Validate a window's inputs and expand eq. (7).

    Args:
        params: QP parameters.
        e: predicted pose errors ``x - x_d``, shape (N, 3) [m] ((3,) means N = 1).
        xd: predicted velocities, shape (N, 3) [m/s].
        F_d: desired forces, shape (N, 3) [N].
        k_prev: stiffness before the window [N/m], 3 values >= 0.
        T_prev: tank energy before the window [J], >= 0.
        dt: step length [s], > 0.

    Raises:
        ConfigError: NaN/inf, wrong shapes or out-of-range input, naming it.
    """
    e_w, xd_w, fd_w, kp, t_prev, dt_f = validate_window_inputs(e, xd, F_d, k_prev, T_prev, dt)
    n = int(e_w.shape[0])
    d = 2.0 * params.damping_ratio * np.sqrt(np.array(kp))
    c = d * xd_w
    sigma = 0 if (params.T_max is not None and t_prev >= params.T_max) else 1
    t_base = t_prev + dt_f * sigma * np.cumsum(np.sum(c * xd_w, axis=1))
    a = dt_f * e_w * xd_w
    boxes = tuple(
        tuple(
            axis_box(float(e_w[i, j]), float(c[i, j]), params.k_min[j], params.k_max[j], params.F_max[j])
            for j in range(3)
        )
        for i in range(n)
    )
    depleted = not t_prev > params.eps
    tank_infeasible = False
    if not depleted:
        # Each row's maximum over the boxes is reached by the same per-step choice, so the rows
        # are jointly feasible iff each row's maximum is >= 0.
        best = 0.0
        for i in range(n):
            for j in range(3):
                aij = float(a[i, j])
                if aij > 0.0:
                    best += aij * (boxes[i][j].hi - params.k_min[j])
                elif aij < 0.0:
                    best += aij * (boxes[i][j].lo - params.k_min[j])
            if not float(t_base[i]) - params.eps + best >= 0.0:
                tank_infeasible = True
                break
    return HorizonProblem(
        params=params,
        e=e_w,
        xd=xd_w,
        F_d=fd_w,
        k_prev=kp,
        T_prev=t_prev,
        dt=dt_f,
        d=d,
        c=c,
        sigma=sigma,
        T_base=t_base,
        a=a,
        boxes=tuple((r[0], r[1], r[2]) for r in boxes),
        depleted=depleted,
        tank_infeasible=tank_infeasible,
    )
