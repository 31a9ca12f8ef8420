"""N-step horizon form of the stiffness QP (paper eq. 7) with the tank propagated over the window."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from vicbench.errors import ConfigError, NotImplementedModeError
from vicbench.optimize import (
    EnergyTank,
    ExactSolver,
    QpsolversSolver,
    SolveStatus,
    StiffnessQPParams,
    build_horizon_problem,
    damping_from_stiffness,
    installed_backends,
    make_solver,
)

PARAMS = StiffnessQPParams()
EXACT = ExactSolver(PARAMS)
CLARABEL = QpsolversSolver(PARAMS)


def random_window(rng: np.random.Generator, n: int, *, draining: bool = False) -> tuple:
    e = rng.normal(0.0, 0.02, (n, 3))
    xd = rng.normal(0.0, 0.05, (n, 3))
    fd = rng.normal(0.0, 20.0, (n, 3))
    if draining:  # table lowering under a high force demand, nearly empty tank: the tank rows bind
        e[:, 2] = rng.uniform(0.02, 0.06, n)
        xd[:, 2] = rng.uniform(-0.3, -0.05, n)
        fd[:, 2] = rng.uniform(20.0, 50.0, n)
        t_prev = 0.4 + float(rng.uniform(1e-6, 5e-3))
    else:
        t_prev = float(rng.uniform(0.41, 0.6))
    kp = rng.uniform(200.0, 1000.0, 3)
    return e, xd, fd, kp, t_prev, 1e-3


def test_horizon_one_equals_the_single_step_problem() -> None:
    rng = np.random.default_rng(0)
    for i in range(150):
        e, xd, fd, kp, t_prev, dt = random_window(rng, 1, draining=i % 3 == 0)
        h = CLARABEL.solve_horizon(e, xd, fd, kp, t_prev, dt)
        ex = EXACT.solve(e[0], xd[0], fd[0], kp, t_prev, dt)
        assert h.horizon == 1 and h.status == ex.status
        np.testing.assert_allclose(h.k[0], ex.k, rtol=1e-6, atol=0)
        assert h.energy[0] == pytest.approx(ex.energy, rel=1e-9, abs=1e-12)
        assert h.cost == pytest.approx(ex.cost, rel=1e-9, abs=1e-9)
        # the exact solver accepts N = 1 through the same entry point
        hx = EXACT.solve_horizon(e, xd, fd, kp, t_prev, dt)
        np.testing.assert_array_equal(hx.k[0], ex.k)
        # and a (3,) vector means N = 1
        h1 = CLARABEL.solve_horizon(e[0], xd[0], fd[0], kp, t_prev, dt)
        np.testing.assert_allclose(h1.k, h.k, rtol=1e-12)


def test_exact_rejects_horizons_longer_than_one() -> None:
    e, xd, fd, kp, t_prev, dt = random_window(np.random.default_rng(1), 4)
    with pytest.raises(NotImplementedModeError, match=r"solver 'exact': horizon N=4 is not implemented"):
        EXACT.solve_horizon(e, xd, fd, kp, t_prev, dt)


def greedy(e: np.ndarray, xd: np.ndarray, fd: np.ndarray, kp: np.ndarray, t_prev: float, dt: float) -> tuple:
    """Step-by-step N = 1 solutions with the window's damping (d from k_prev): feasible for the window QP."""
    ks, energy, cost = [], t_prev, 0.0
    for i in range(e.shape[0]):
        r = EXACT.solve(e[i], xd[i], fd[i], kp, energy, dt)
        ks.append(r.k)
        energy = r.energy
        cost += r.cost
    return np.array(ks), cost


def test_tank_floor_holds_at_every_step_of_the_window() -> None:
    rng = np.random.default_rng(2)
    seen = Counter()
    for i in range(40):
        n = int(rng.integers(2, 12))
        e, xd, fd, kp, t_prev, dt = random_window(rng, n, draining=i % 2 == 0)
        res = CLARABEL.solve_horizon(e, xd, fd, kp, t_prev, dt)
        prob = build_horizon_problem(PARAMS, e, xd, fd, kp, t_prev, dt)
        assert res.k.shape == (n, 3)
        assert np.all(res.k >= np.array(PARAMS.k_min)) and np.all(res.k <= np.array(PARAMS.k_max))
        np.testing.assert_allclose(res.energy, prob.energies(res.k), rtol=1e-12)
        assert np.all(res.energy >= PARAMS.eps - 1e-10), res.energy
        # an independent tank observer driven by the window's stiffness agrees with the prediction while its
        # port is open (above eps; at exactly eps the true port closes, see horizon.py) and the first step,
        # the one a receding-horizon controller applies, is always exact
        tank = EnergyTank(PARAMS)
        tank.reset(t_prev)
        d = damping_from_stiffness(kp)
        for j in range(n):
            out = tank.step(res.k[j], e[j], xd[j], d, dt)
            if not out.port_open:
                break
            assert tank.energy >= PARAMS.eps - 1e-10
            assert tank.energy == pytest.approx(res.energy[j], rel=1e-9, abs=1e-12)
            seen["observer_steps"] += 1
        if res.status == SolveStatus.OPTIMAL:
            forces = res.k * e + d * xd
            assert np.all(np.abs(forces) <= np.array(PARAMS.F_max) * (1 + 1e-9))
        # optimality: never worse than the greedy sequence of N = 1 optima, which is feasible for the window
        k_greedy, cost_greedy = greedy(e, xd, fd, kp, t_prev, dt)
        assert prob.cost(k_greedy) == pytest.approx(cost_greedy, rel=1e-9)
        assert res.cost <= cost_greedy * (1 + 1e-9) + 1e-9
        seen["tank_active"] += bool(np.any(res.tank_active))
        seen["better_than_greedy"] += res.cost < cost_greedy * (1 - 1e-6)
        seen[res.status.value] += 1
    assert seen["tank_active"] >= 10 and seen["better_than_greedy"] >= 3 and seen["observer_steps"] > 150, seen


@pytest.mark.parametrize("backend", ["quadprog", "daqp"])
def test_horizon_agrees_with_an_active_set_backend(backend: str) -> None:
    if backend not in installed_backends():
        pytest.skip(f"qpsolvers backend {backend} not installed")
    rng = np.random.default_rng(3)
    other = make_solver(f"qpsolvers:{backend}")
    for i in range(20):
        args = random_window(rng, int(rng.integers(2, 8)), draining=i % 2 == 0)
        a = CLARABEL.solve_horizon(*args)
        b = other.solve_horizon(*args)
        assert a.status == b.status
        np.testing.assert_allclose(a.k, b.k, rtol=1e-6, atol=0)


def test_depleted_window_returns_k_min_everywhere() -> None:
    e, xd, fd, kp, _, dt = random_window(np.random.default_rng(4), 5)
    res = CLARABEL.solve_horizon(e, xd, fd, kp, PARAMS.eps, dt)
    assert res.status == SolveStatus.TANK_DEPLETED
    np.testing.assert_array_equal(res.k, np.tile(PARAMS.k_min, (5, 1)))
    assert np.all(np.diff(np.concatenate([[PARAMS.eps], res.energy])) >= 0.0)  # only dissipation flows in


def test_window_shapes_are_checked() -> None:
    e, xd, fd, kp, t_prev, dt = random_window(np.random.default_rng(5), 4)
    with pytest.raises(ConfigError, match=r"^F_d: expected shape \(4, 3\), got shape \(3, 3\)"):
        CLARABEL.solve_horizon(e, xd, fd[:3], kp, t_prev, dt)
    xd[2, 1] = np.nan
    with pytest.raises(ConfigError, match=r"^xd: values must be finite"):
        CLARABEL.solve_horizon(e, xd, fd, kp, t_prev, dt)
