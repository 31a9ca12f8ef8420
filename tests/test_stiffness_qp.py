"""Online stiffness QP (paper eq. 17): exact solver vs qpsolvers references, KKT, passivity, robustness.

Oracles are independent of the code under test: a generic QP solver on the
matrices (Clarabel with pinned tolerances, plus any other installed active-set
backend), KKT multipliers recomputed from the raw inputs with NNLS, and the
energy tank run as a separate observer.
"""

from __future__ import annotations

import math
from collections import Counter
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.optimize import nnls

from vicbench.errors import ConfigError
from vicbench.optimize import (
    ActiveBound,
    EnergyTank,
    ExactSolver,
    QpsolversSolver,
    SolveStatus,
    StiffnessQPParams,
    StiffnessQPResult,
    available_solvers,
    damping_from_stiffness,
    installed_backends,
    make_solver,
    register_solver,
    simulate_tank,
    solve_stiffness_qp,
)

PARAMS = StiffnessQPParams()
EXACT = ExactSolver(PARAMS)
CLARABEL = QpsolversSolver(PARAMS, backend="clarabel")
# With an energy ceiling, sigma = 0 above it: the only regime where the tank row can be infeasible.
PARAMS_CEIL = StiffnessQPParams(T_max=0.45)

Instance = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float, float]


# ----------------------------------------------------------------------------- instances


def random_instance(rng: np.random.Generator) -> Instance:
    """A realistic instance with, at random, the degeneracies the solver must handle."""
    e = rng.normal(0.0, 0.02, 3)
    xd = rng.normal(0.0, 0.05, 3)
    fd = rng.normal(0.0, 20.0, 3)
    kp = rng.uniform(200.0, 1000.0, 3)
    t_prev = float(rng.uniform(0.4, 0.6))
    dt = float(rng.choice([1e-3, 1e-2, 0.1]))
    r = rng.random(8)
    if r[0] < 0.15:
        e[rng.random(3) < 0.5] = 0.0  # e = 0 on some axes: u_j = k_min exactly (degenerate bound)
    if r[1] < 0.15:
        xd[rng.random(3) < 0.5] = 0.0
    if r[2] < 0.05:
        t_prev = 0.4  # exactly at eps: depleted
    elif r[3] < 0.3:
        t_prev = 0.4 + 10.0 ** rng.uniform(-9, -4)  # nearly empty tank: tank row often active
    if r[4] < 0.1:
        fd *= 5.0  # out of reach: stiffness bounds active
    if r[5] < 0.15:
        e *= 10.0  # large displacement and a force demand beyond F_max: force bound active
        fd = np.sign(e) * rng.uniform(40.0, 300.0, 3)
    if r[6] < 0.08:
        j = int(rng.integers(3))
        xd[j] = float(rng.choice([-3.0, 3.0]))  # |d xd| can exceed F_max: force bound infeasible
        if rng.random() < 0.5:
            e[j] = 0.0
    return e, xd, fd, kp, t_prev, dt


def crafted_instances() -> list[Instance]:
    z3 = np.zeros(3)
    kp = np.full(3, 300.0)
    return [
        (z3, z3, z3, kp, 0.5, 1e-3),  # e = 0, xd = 0: k = k_min, cost 0
        (np.array([0.0, 0.0, 0.01]), z3, np.array([0.0, 0.0, 20.0]), kp, 0.4, 1e-3),  # T exactly eps
        # all axes at k_max (F_d large and positive, e small positive): every bound active
        (np.full(3, 0.01), z3, np.full(3, 55.0), kp, 0.5, 1e-3),
        # force upper bound active: k_z e_z would exceed F_max
        (np.array([0.0, 0.0, 0.1]), z3, np.array([0.0, 0.0, 200.0]), kp, 0.5, 1e-3),
        # tank row active: lowering (e_z > 0, xd_z < 0) with a nearly empty tank and a high F_d
        (np.array([0.0, 0.0, 0.03]), np.array([0.0, 0.0, -0.2]), np.array([0.0, 0.0, 25.0]), kp, 0.4 + 1e-5, 1e-3),
        # tank row active on two axes at once
        (np.array([0.02, 0.0, 0.03]), np.array([-0.1, 0.0, -0.2]), np.array([15.0, 0.0, 25.0]), kp, 0.4 + 2e-5, 1e-3),
        # force bound infeasible with e = 0: |d xd| > F_max whatever k
        (z3, np.array([0.0, 0.0, 3.0]), np.array([0.0, 0.0, 10.0]), np.full(3, 1000.0), 0.5, 1e-3),
        # force bound infeasible with e != 0: the force interval lies above k_max
        (
            np.array([0.0, 0.0, 0.01]),
            np.array([0.0, 0.0, -3.0]),
            np.array([0.0, 0.0, 10.0]),
            np.full(3, 1000.0),
            0.5,
            1e-3,
        ),
    ]


# Tank row infeasible over the force box (with PARAMS_CEIL, T_prev above the ceiling so sigma = 0): the force
# bound F_z >= -F_max forces k_z above k_min, which drains more than the tank holds.
TANK_INFEASIBLE: Instance = (
    np.array([0.0, 0.0, 0.05]),
    np.array([0.0, 0.0, -2.0]),
    np.zeros(3),
    np.full(3, 1000.0),
    0.46,
    0.1,
)


def instance_set(n: int, seed: int) -> list[Instance]:
    rng = np.random.default_rng(seed)
    return crafted_instances() + [random_instance(rng) for _ in range(n)]


# ----------------------------------------------------------------------------- independent model


def model(params: StiffnessQPParams, inst: Instance, k: Any) -> dict[str, Any]:
    """Force, cost, tank energy and cost gradient at k, straight from the paper's formulas."""
    e, xd, fd, kp, t_prev, dt = (np.asarray(x, dtype=float) if i < 4 else float(x) for i, x in enumerate(inst))
    k = np.asarray(k, dtype=float)
    kmin, q, r = np.array(params.k_min), np.array(params.Q), np.array(params.R)
    d = 2 * 0.707 * np.sqrt(kp)
    force = k * e + d * xd
    sigma = 0.0 if params.T_max is not None and t_prev >= params.T_max else 1.0
    port = float(np.sum((k - kmin) * e * xd)) if t_prev > params.eps else 0.0
    return {
        "force": force,
        "cost": 0.5 * float(np.sum(q * (force - fd) ** 2) + np.sum(r * (k - kmin) ** 2)),
        "energy": t_prev + dt * (sigma * float(np.sum(d * xd * xd)) + port),
        "grad": q * e * (force - fd) + r * (k - kmin),
        "grad_scale": max(1.0, float(np.max(np.abs(q * e * (force - fd)))), float(np.max(r * np.abs(k - kmin)))),
        "tank_coeff": dt * e * xd,
        "e": e,
    }


def assert_feasible(params: StiffnessQPParams, inst: Instance, res: StiffnessQPResult) -> None:
    """Every constraint the status claims holds, and energy/cost are reported correctly."""
    k = np.array(res.k)
    kmin, kmax, fmax = np.array(params.k_min), np.array(params.k_max), np.array(params.F_max)
    assert np.all(k >= kmin) and np.all(k <= kmax), res
    m = model(params, inst, k)
    assert res.energy == pytest.approx(m["energy"], rel=1e-12, abs=1e-15)
    assert res.cost == pytest.approx(m["cost"], rel=1e-9, abs=1e-9)
    if res.status == SolveStatus.TANK_DEPLETED:
        assert inst[4] <= params.eps
        np.testing.assert_array_equal(k, kmin)
        return
    assert inst[4] > params.eps
    assert res.energy >= params.eps - 1e-12  # the tank floor holds in every non-depleted case
    if res.status == SolveStatus.OPTIMAL:
        assert np.all(np.abs(m["force"]) <= fmax * (1 + 1e-9)), (m["force"], res)


def kkt(params: StiffnessQPParams, inst: Instance, k: Any) -> tuple[float, dict[str, float]]:
    """Stationarity residual with NNLS multipliers on the constraints active at k (independent of the solver)."""
    m = model(params, inst, k)
    k = np.asarray(k, dtype=float)
    kmin, kmax, fmax = np.array(params.k_min), np.array(params.k_max), np.array(params.F_max)
    cols: list[np.ndarray] = []
    names: list[str] = []
    for j in range(3):
        unit = np.eye(3)[j]
        if k[j] - kmin[j] <= 1e-9 * kmax[j]:
            cols.append(-unit)  # k_min - k_j <= 0
            names.append(f"k_min[{j}]")
        if kmax[j] - k[j] <= 1e-9 * kmax[j]:
            cols.append(unit)
            names.append(f"k_max[{j}]")
        ej = m["e"][j]
        if ej != 0.0:
            if (fmax[j] - m["force"][j]) / abs(ej) <= 1e-6:
                cols.append(ej * unit)  # F_j - F_max <= 0
                names.append(f"f_max[{j}]")
            if (fmax[j] + m["force"][j]) / abs(ej) <= 1e-6:
                cols.append(-ej * unit)
                names.append(f"f_min[{j}]")
    a = m["tank_coeff"]
    if np.any(a != 0.0) and (m["energy"] - params.eps) / float(np.max(np.abs(a))) <= 1e-6:
        cols.append(-a)  # eps - T_new(k) <= 0
        names.append("tank")
    grad = m["grad"]
    if not cols:
        return float(np.max(np.abs(grad))) / m["grad_scale"], {}
    A = np.array(cols).T
    # scale columns so that NNLS is well conditioned, then unscale the multipliers
    s = np.max(np.abs(A), axis=0)
    mu, _ = nnls(A / s, -grad)
    resid = A @ (mu / s) + grad
    return float(np.max(np.abs(resid))) / m["grad_scale"], dict(zip(names, (mu / s).tolist(), strict=True))


# ----------------------------------------------------------------------------- parameters


def test_default_parameters_are_the_papers() -> None:
    p = StiffnessQPParams()
    assert p.k_min == (200.0, 200.0, 200.0)
    assert p.k_max == (1000.0, 1000.0, 1000.0)
    assert p.F_max == (60.0, 60.0, 60.0)
    assert p.Q == (3200.0, 3200.0, 3200.0)
    assert p.R == (1.0, 1.0, 1.0)
    assert (p.eps, p.x0, p.T0, p.T_max, p.damping_ratio) == (0.4, 1.0, 0.5, None, 0.707)
    assert p.tank.eps == 0.4 and p.tank.k_min == p.k_min
    assert hash(p) == hash(StiffnessQPParams(k_min=200, Q=np.full(3, 3200.0)))
    with pytest.raises(AttributeError):
        p.eps = 0.1  # type: ignore[misc]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"k_min": -1.0}, "k_min: every element must be >= 0.0 and <= inf, got [-1.0, -1.0, -1.0]"),
        ({"k_max": [1000.0, 100.0, 1000.0]}, "k_max: every element must be >= the matching k_min element"),
        ({"k_max": math.inf}, "k_max: values must be finite, got [inf, inf, inf]"),
        ({"F_max": 0.0}, "F_max: every element must be > 0.0 and <= inf, got [0.0, 0.0, 0.0]"),
        ({"Q": [1.0, math.nan, 1.0]}, "Q: values must be finite, got [1.0, nan, 1.0]"),
        ({"R": 0.0}, "R: every element must be > 0.0 and <= inf, got [0.0, 0.0, 0.0]"),
        ({"eps": -0.1}, "eps: -0.1 is outside the allowed range (0.0, inf)"),
        ({"x0": 0.8}, "x0: initial tank energy x0**2/2 = 0.32000000000000006 J must be > eps = 0.4 J"),
        ({"T_max": 0.4}, "T_max: 0.4 is outside the allowed range (0.4, inf)"),
        ({"damping_ratio": -1.0}, "damping_ratio: -1.0 is outside the allowed range [0.0, inf)"),
    ],
)
def test_parameter_validation_names_field_and_range(kwargs: dict, message: str) -> None:
    with pytest.raises(ConfigError) as info:
        StiffnessQPParams(**kwargs)
    assert str(info.value).startswith(message)


# ----------------------------------------------------------------------------- exact vs reference


@pytest.mark.parametrize("params", [PARAMS, PARAMS_CEIL], ids=["paper", "ceiling"])
def test_exact_matches_clarabel_on_random_and_degenerate_instances(params: StiffnessQPParams) -> None:
    """k within 1e-6 relative, cost within 1e-9 relative (absolute 1e-9 where the optimal cost is ~0)."""
    exact, clarabel = ExactSolver(params), QpsolversSolver(params)
    insts = instance_set(500, seed=1)
    if params.T_max is not None:
        insts.append(TANK_INFEASIBLE)
    seen: Counter[str] = Counter()
    for inst in insts:
        ex = exact.solve(*inst)
        ref = clarabel.solve(*inst)
        assert ex.status == ref.status, (inst, ex, ref)
        np.testing.assert_allclose(ex.k, ref.k, rtol=1e-6, atol=0, err_msg=str((inst, ex, ref)))
        assert abs(ex.cost - ref.cost) <= 1e-9 * max(abs(ref.cost), 1.0), (inst, ex, ref)
        assert_feasible(params, inst, ex)
        assert_feasible(params, inst, ref)
        if ex.tank_multiplier > 0.0:  # the reference's dual of the tank row, mapped back to natural units
            assert ref.tank_multiplier == pytest.approx(ex.tank_multiplier, rel=1e-6)
        seen[ex.status.value] += 1
        seen["tank_active"] += ex.tank_active
        seen["force_active"] += any(b in (ActiveBound.F_MIN, ActiveBound.F_MAX) for b in ex.active)
        seen["all_axes_bound"] += all(b is not ActiveBound.NONE for b in ex.active) and ex.status == "optimal"
        seen["k_max"] += ActiveBound.K_MAX in ex.active
        seen["e_zero"] += bool(np.any(inst[0] == 0.0))
        seen["xd_zero"] += bool(np.any(inst[1] == 0.0))
        seen["T_eq_eps"] += inst[4] == PARAMS.eps
    # the instance set really exercises every case (otherwise this test could not fail on them)
    for case in ("optimal", "tank_depleted", "infeasible_relaxed", "tank_active", "force_active"):
        assert seen[case] >= 10, seen
    if params.T_max is not None:
        assert exact.solve(*TANK_INFEASIBLE).k == params.k_min
    for case in ("all_axes_bound", "k_max", "e_zero", "xd_zero", "T_eq_eps"):
        assert seen[case] >= 5, seen


@pytest.mark.parametrize(
    ("backend", "rtol"),
    [("quadprog", 1e-9), ("daqp", 1e-9), ("osqp", 1e-7), ("qpalm", 1e-7), ("piqp", 1e-5), ("highs", 1e-3)],
)
@pytest.mark.filterwarnings("ignore:The default value of raise_error:PendingDeprecationWarning")  # osqp 1.x
def test_exact_matches_other_installed_backends(backend: str, rtol: float) -> None:
    """Further references where installed (active-set quadprog/daqp are exact to rounding)."""
    if backend not in installed_backends():
        pytest.skip(f"qpsolvers backend {backend} not installed")
    ref_solver = QpsolversSolver(PARAMS, backend=backend)
    for inst in instance_set(60, seed=2):
        ex = EXACT.solve(*inst)
        ref = ref_solver.solve(*inst)
        assert ex.status == ref.status
        np.testing.assert_allclose(ex.k, ref.k, rtol=rtol, atol=0, err_msg=str((backend, inst)))


def test_kkt_conditions_hold_at_the_exact_solution() -> None:
    checked = Counter()
    for inst in instance_set(1500, seed=3):
        res = EXACT.solve(*inst)
        if res.status != SolveStatus.OPTIMAL:
            continue
        resid, mu = kkt(PARAMS, inst, res.k)
        assert resid <= 1e-8, (inst, res, mu, resid)
        assert all(v >= 0.0 for v in mu.values())
        checked["optimal"] += 1
        checked["tank"] += "tank" in mu and mu["tank"] > 0
        # complementary slackness of the tank row: multiplier > 0 only at the floor
        if res.tank_multiplier > 0.0:
            assert res.energy == pytest.approx(PARAMS.eps, abs=1e-12)
            # the solver's multiplier equals the one implied by any axis strictly inside its box
            m = model(PARAMS, inst, res.k)
            free = [j for j, b in enumerate(res.active) if b is ActiveBound.NONE and m["tank_coeff"][j] != 0.0]
            for j in free:
                lam = m["grad"][j] / m["tank_coeff"][j]
                assert res.tank_multiplier == pytest.approx(lam, rel=1e-6)
                checked["lambda"] += 1
        else:
            assert "tank" not in mu or mu["tank"] <= 1e-9 * max(1.0, max(mu.values()))
    assert checked["optimal"] > 800 and checked["tank"] > 20 and checked["lambda"] > 20, checked


def test_kkt_check_rejects_a_wrong_answer() -> None:
    """The KKT oracle can fail: a perturbed optimum is not stationary."""
    inst = crafted_instances()[4]
    res = EXACT.solve(*inst)
    assert kkt(PARAMS, inst, res.k)[0] <= 1e-8
    k_bad = np.array(res.k) + np.array([0.0, 0.0, -1.0])
    assert kkt(PARAMS, inst, k_bad)[0] > 1e-3


def test_a_paper_contact_step_by_hand() -> None:
    """In contact along z with a free tank: k_z = (R k_min + Q e (F_d - d xd)) / (Q e^2 + R)."""
    e, xd, fd, kp = (0.0, 0.0, 0.02), (0.0, 0.0, 0.0), (0.0, 0.0, 15.0), (200.0, 200.0, 200.0)
    res = EXACT.solve(e, xd, fd, kp, 0.5, 1e-3)
    kz = (1.0 * 200.0 + 3200.0 * 0.02 * 15.0) / (3200.0 * 0.02**2 + 1.0)
    assert res.k == pytest.approx((200.0, 200.0, kz), rel=1e-15)
    assert res.status == SolveStatus.OPTIMAL and not res.tank_active
    assert res.active == (ActiveBound.K_MIN, ActiveBound.K_MIN, ActiveBound.NONE)
    assert res.active_constraints == frozenset({"k_min[0]", "k_min[1]"})
    assert res.energy == 0.5


# ----------------------------------------------------------------------------- defined answers


def test_depleted_tank_returns_k_min() -> None:
    inst = (np.array([0.0, 0.0, 0.05]), np.array([0.0, 0.0, 0.1]), np.array([0.0, 0.0, 30.0]), np.full(3, 500.0))
    for solver in (EXACT, CLARABEL):
        res = solver.solve(*inst, PARAMS.eps, 1e-3)
        assert res.status == SolveStatus.TANK_DEPLETED
        assert res.k == PARAMS.k_min
        d = 2 * 0.707 * math.sqrt(500.0)
        assert res.energy == pytest.approx(0.4 + 1e-3 * d * 0.01, rel=1e-14)  # port closed, dissipation in
        above = solver.solve(*inst, math.nextafter(PARAMS.eps, 1.0), 1e-3)
        assert above.status == SolveStatus.OPTIMAL


def test_infeasible_force_with_zero_error_keeps_the_usual_objective() -> None:
    """|d xd| > F_max with e = 0: the force does not depend on k, so the answer is the k-only optimum (k_min)."""
    e, xd, fd, kp = (0.0, 0.0, 0.0), (0.0, 0.0, 3.0), (0.0, 0.0, 10.0), (1000.0,) * 3
    res = EXACT.solve(e, xd, fd, kp, 0.5, 1e-3)
    assert res.status == SolveStatus.INFEASIBLE_RELAXED
    assert res.k == (200.0, 200.0, 200.0)
    assert 2 * 0.707 * math.sqrt(1000.0) * 3.0 > 60.0  # really infeasible


def test_infeasible_force_interval_above_k_max_gives_least_violation() -> None:
    e, xd, fd, kp = (0.0, 0.0, 0.01), (0.0, 0.0, -3.0), (0.0, 0.0, 10.0), (1000.0,) * 3
    c = 2 * 0.707 * math.sqrt(1000.0) * -3.0
    assert (-60.0 - c) / 0.01 > 1000.0  # F >= -F_max needs k_z above k_max
    res = EXACT.solve(e, xd, fd, kp, 0.5, 1e-3)
    assert res.status == SolveStatus.INFEASIBLE_RELAXED
    assert res.k[2] == 1000.0  # the closest point: least force violation within the stiffness bounds
    for k_other in (200.0, 600.0, 999.0):  # any other k_z violates the force bound more
        assert abs(k_other * 0.01 + c) - 60.0 > abs(1000.0 * 0.01 + c) - 60.0
    ref = CLARABEL.solve(e, xd, fd, kp, 0.5, 1e-3)
    assert ref.status == res.status and ref.k == pytest.approx(res.k, rel=1e-6)


def test_infeasible_tank_row_falls_back_to_k_min() -> None:
    inst = TANK_INFEASIBLE
    lo_z = (-60.0 - 2 * 0.707 * math.sqrt(1000.0) * -2.0) / 0.05
    assert 200.0 < lo_z < 1000.0  # force bound forces k_z above k_min ...
    assert inst[4] >= PARAMS_CEIL.T_max  # sigma = 0: no dissipation stored
    assert inst[4] + 0.1 * 0.05 * -2.0 * (lo_z - 200.0) < PARAMS_CEIL.eps  # ... so the port empties the tank
    for solver in (ExactSolver(PARAMS_CEIL), QpsolversSolver(PARAMS_CEIL)):
        res = solver.solve(*inst)
        assert res.status == SolveStatus.INFEASIBLE_RELAXED
        assert res.k == PARAMS_CEIL.k_min
        assert res.energy == inst[4] > PARAMS_CEIL.eps
    # below the ceiling the stored dissipation always covers what the force bound drains (problem.py, rule 3)
    res = EXACT.solve(*inst)
    assert res.status == SolveStatus.OPTIMAL and res.k[2] >= lo_z and res.energy >= PARAMS.eps


# ----------------------------------------------------------------------------- passivity in closed loop


def test_tank_never_falls_below_eps_in_closed_loop() -> None:
    """Random-walk e, xd, F_d (mostly table lowering under a high force demand, which drains the tank);
    the QP's k keeps an independent tank observer above eps at every step."""
    rng = np.random.default_rng(5)
    dt, n = 1e-3, 4000
    tank = EnergyTank(PARAMS)
    k_prev = np.array(PARAMS.k_min)
    e = np.array([0.0, 0.0, 0.04])
    xd = np.array([0.0, 0.0, -0.05])
    fd = np.array([0.0, 0.0, 40.0])
    stats: Counter[str] = Counter()
    ks, es, xds = [], [], []
    for i in range(n):
        e = np.clip(e + rng.normal(0, 1e-3, 3), [-0.05, -0.05, 0.0], [0.05, 0.05, 0.08])
        xd = np.clip(xd + rng.normal(0, 5e-3, 3), [-0.1, -0.1, -0.12], [0.1, 0.1, 0.06])
        fd = np.clip(fd + rng.normal(0, 0.5, 3), [-10.0, -10.0, 10.0], [10.0, 10.0, 55.0])
        res = EXACT.solve(e, xd, fd, k_prev, tank.energy, dt)
        out = tank.step(res.k, e, xd, damping_from_stiffness(k_prev), dt)
        assert out.energy == pytest.approx(res.energy, rel=1e-12, abs=1e-15)  # QP prediction = observer
        assert tank.energy >= PARAMS.eps - 1e-12, (i, res)
        stats[res.status.value] += 1
        stats["tank_active"] += res.tank_active
        stats["drained"] += out.port_power < 0.0
        ks.append(res.k)
        es.append(e)
        xds.append(xd)
        k_prev = np.array(res.k)
    assert stats["tank_active"] > 50 and stats["drained"] > 500, stats
    # the same motion at constant high stiffness would have broken the floor: the constraint does the work
    k_hs = np.tile(PARAMS.k_max, (n, 1))
    hs = simulate_tank(k_hs, es, xds, damping_from_stiffness(k_hs), dt, PARAMS)
    assert hs.fell_below_floor


# ----------------------------------------------------------------------------- robustness


finite = st.floats(allow_nan=False, allow_infinity=False)
vec = st.tuples(finite, finite, finite)


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    e=vec,
    xd=vec,
    fd=vec,
    kp=st.tuples(*[st.floats(0.0, 1.7e308)] * 3),
    t_prev=st.floats(0.0, 1.7e308),
    dt=st.floats(min_value=5e-324, max_value=1.7e308),
)
def test_k_within_bounds_for_any_finite_input(
    e: tuple, xd: tuple, fd: tuple, kp: tuple, t_prev: float, dt: float
) -> None:
    res = EXACT.solve(e, xd, fd, kp, t_prev, dt)
    assert all(lo <= k <= hi for k, lo, hi in zip(res.k, PARAMS.k_min, PARAMS.k_max, strict=True)), res
    assert isinstance(res.status, SolveStatus)


@settings(max_examples=150, deadline=None)
@given(
    k_min=st.floats(0.0, 1e4),
    span=st.floats(0.0, 1e4),
    f_max=st.floats(1e-3, 1e3),
    q=st.floats(0.0, 1e5),
    r=st.floats(1e-6, 1e3),
    e=st.tuples(*[st.floats(-1.0, 1.0)] * 3),
    xd=st.tuples(*[st.floats(-5.0, 5.0)] * 3),
    fd=st.tuples(*[st.floats(-500.0, 500.0)] * 3),
    t_prev=st.floats(0.0, 2.0),
)
def test_k_within_bounds_and_tank_floor_for_any_parameters(
    k_min: float, span: float, f_max: float, q: float, r: float, e: tuple, xd: tuple, fd: tuple, t_prev: float
) -> None:
    params = StiffnessQPParams(k_min=k_min, k_max=k_min + span, F_max=f_max, Q=q, R=r)
    res = ExactSolver(params).solve(e, xd, fd, (k_min + span,) * 3, t_prev, 1e-3)
    assert all(k_min <= k <= k_min + span for k in res.k)
    inst = (np.array(e), np.array(xd), np.array(fd), np.full(3, k_min + span), t_prev, 1e-3)
    assert_feasible(params, inst, res)


def test_input_types_give_identical_results() -> None:
    rng = np.random.default_rng(9)
    for _ in range(50):
        e, xd, fd, kp, t_prev, dt = random_instance(rng)
        ref = EXACT.solve(tuple(e.tolist()), tuple(xd.tolist()), tuple(fd.tolist()), tuple(kp.tolist()), t_prev, dt)
        variants = [
            (e, xd, fd, kp, t_prev, dt),
            (list(e), list(xd), list(fd), list(kp), np.float64(t_prev), np.float64(dt)),  # NumPy scalars
            (e.tolist(), xd.tolist(), fd.tolist(), kp.tolist(), t_prev, dt),
            (e.reshape(1, 3)[0], tuple(np.float64(x) for x in xd), fd, kp, t_prev, dt),
        ]
        for args in variants:
            assert EXACT.solve(*args) == ref
    ints = EXACT.solve(np.array([0, 0, 1]) * 0, [0, 0, 0], [0, 0, 10], np.array([300, 300, 300]), 1, 1)
    assert ints == EXACT.solve((0.0,) * 3, (0.0,) * 3, (0.0, 0.0, 10.0), (300.0,) * 3, 1.0, 1.0)


GOOD = {"e": (0.0, 0.0, 0.01), "xd": (0.0, 0.0, 0.0), "F_d": (0.0, 0.0, 10.0), "k_prev": (300.0,) * 3}


@pytest.mark.parametrize("solver", ["exact", "qpsolvers"])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("name", ["e", "xd", "F_d", "k_prev", "T_prev", "dt"])
def test_nan_and_inf_are_rejected_naming_the_input(solver: str, bad: float, name: str) -> None:
    args: dict[str, Any] = {**GOOD, "T_prev": 0.5, "dt": 1e-3}
    if name in GOOD:
        args[name] = (0.0, bad, 0.0)
        message = f"{name}: values must be finite, got [0.0, {bad}, 0.0]"
    else:
        args[name] = bad
        message = f"{name}: expected a finite number, got {bad}"
    s = make_solver(solver)
    with pytest.raises(ConfigError) as info:
        s.solve(args["e"], args["xd"], args["F_d"], args["k_prev"], args["T_prev"], args["dt"])
    assert str(info.value) == message


@pytest.mark.parametrize(
    ("name", "value", "message"),
    [
        ("k_prev", (300.0, -1.0, 300.0), "k_prev: every element must be >= 0.0, got [300.0, -1.0, 300.0]"),
        ("dt", True, "dt: expected a number, got True"),
        ("T_prev", -0.1, "T_prev: -0.1 is outside the allowed range: must be >= 0.0"),
        ("dt", 0.0, "dt: 0.0 is outside the allowed range: must be > 0.0"),
        ("e", (0.0, 0.0), "e: expected a scalar or shape (3,), got shape (2,)"),
        ("F_d", "abc", "F_d: expected 3 finite numbers, got 'abc'"),
        ("T_prev", "0.5", "T_prev: expected a number, got '0.5'"),
    ],
)
def test_out_of_range_inputs_are_rejected(name: str, value: object, message: str) -> None:
    args: dict[str, Any] = {**GOOD, "T_prev": 0.5, "dt": 1e-3}
    args[name] = value
    for s in (EXACT, CLARABEL):
        with pytest.raises(ConfigError) as info:
            s.solve(args["e"], args["xd"], args["F_d"], args["k_prev"], args["T_prev"], args["dt"])
        assert str(info.value).startswith(message)


# ----------------------------------------------------------------------------- registry


def test_registry_builds_the_named_solvers() -> None:
    assert {"exact", "qpsolvers"} <= set(available_solvers())
    assert isinstance(make_solver("exact"), ExactSolver)
    q = make_solver("qpsolvers:clarabel", PARAMS)
    assert isinstance(q, QpsolversSolver) and q.name == "qpsolvers:clarabel"
    assert q.options["tol_gap_abs"] == 1e-15  # pinned reference tolerances
    res = solve_stiffness_qp((0.0, 0.0, 0.02), (0.0, 0.0, 0.0), (0.0, 0.0, 15.0), (200.0,) * 3, 0.5, 1e-3)
    assert res == EXACT.solve((0.0, 0.0, 0.02), (0.0, 0.0, 0.0), (0.0, 0.0, 15.0), (200.0,) * 3, 0.5, 1e-3)


def test_unknown_solver_lists_valid_names_and_install_hint() -> None:
    with pytest.raises(ConfigError) as info:
        make_solver("gurobi")
    msg = str(info.value)
    assert msg.startswith("solver: unknown stiffness QP solver 'gurobi'; valid names: 'exact', 'qpsolvers'")
    assert "qpsolvers:<backend>" in msg and "clarabel" in msg and "pip install" in msg
    with pytest.raises(
        ConfigError, match=r"backend: qpsolvers backend 'nope' is not installed; installed backends: .*clarabel"
    ):
        make_solver("qpsolvers:nope")
    with pytest.raises(ConfigError, match="unknown stiffness QP solver 'exact:fast'"):
        make_solver("exact:fast")


def test_register_a_plugin_solver() -> None:
    class LowStiffness:
        name = "ls"

        def __init__(self, params: StiffnessQPParams) -> None:
            self.params = params

        def solve(self, e: Any, xd: Any, F_d: Any, k_prev: Any, T_prev: float, dt: float) -> StiffnessQPResult:
            b = ActiveBound.K_MIN
            return StiffnessQPResult(self.params.k_min, SolveStatus.OPTIMAL, (b, b, b), False, T_prev, 0.0, 0.0, "ls")

        def solve_horizon(self, *args: Any) -> Any:
            raise NotImplementedError

    register_solver("test-ls", LowStiffness, overwrite=True)
    assert make_solver("test-ls").solve(*GOOD.values(), 0.5, 1e-3).k == PARAMS.k_min
    with pytest.raises(ConfigError, match="already registered"):
        register_solver("test-ls", LowStiffness)
    with pytest.raises(ConfigError, match="without ':'"):
        register_solver("a:b", LowStiffness)
