"""The compiled kernels against their NumPy / pure-Python oracles, on random states (hypothesis)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg
from helpers import assert_close
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from oracles.python_exact_qp import PythonExactSolver
from scipy.linalg import lapack

from vicbench.closed_loop import ClosedLoop
from vicbench.control.damping import double_diagonalization_damping
from vicbench.control.modes import MotionMode
from vicbench.control.momentum_observer import MomentumObserver
from vicbench.control.numpy_impedance import NumpyImpedanceController
from vicbench.control.numpy_observer import NumpyMomentumObserver
from vicbench.control.params import ControllerParams
from vicbench.kernels import exact_qp, jit, linalg
from vicbench.kernels.damping import double_diagonalization
from vicbench.kernels.kinematics import tcp_kinematics
from vicbench.kernels.tank import tank_advance
from vicbench.optimize import EnergyTank, ExactSolver, StiffnessQPParams, TankParams

RTOL = 1e-12  # relative to the largest magnitude of the oracle's value (helpers.assert_close)
CONTROLLER_RTOL = 1e-10
"""For the compiled controller against its NumPy twin on random states: their model terms come from two
codes (the compiled rigid-body pass, Pinocchio), equal to 1e-12 relative (tests/test_rigid_body.py), and the
law solves with M_a and Lambda_W^-1, which amplifies that by their condition numbers (CI's hypothesis run
found 1.1e-12 relative in the requested torque at one state): 1e-10 leaves two decades above the
rounding, six below a physical torque error."""
SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
seeds = st.integers(0, 2**32 - 1)


@pytest.fixture(scope="module")
def loop() -> ClosedLoop:
    return ClosedLoop()


def _spd(rng: np.random.Generator, n: int, cond: float = 1e3) -> np.ndarray:
    u, _ = np.linalg.qr(rng.normal(size=(n, n)))
    w = np.exp(rng.uniform(0.0, np.log(cond), n))
    return (u * w) @ u.T


def _random_state(loop: ClosedLoop, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    q = loop.plant.q + np.r_[rng.normal(0, 0.3, 2), rng.normal(0, 0.5), rng.normal(0, 0.3, 7)]
    return q, rng.normal(0, 0.5, 10)


@SETTINGS
@given(seed=seeds, angle=st.sampled_from([1e-9, 1e-5, 1e-3, 0.3, 1.5, 3.0]))
def test_log3_matches_pinocchio(seed, angle):
    rng = np.random.default_rng(seed)
    axis = rng.normal(size=3)
    r = pin.exp3(axis / np.linalg.norm(axis) * angle * rng.uniform(0.5, 1.0))
    out = np.empty(3)
    linalg.log3(r, out)
    assert_close(out, pin.log3(r), rtol=RTOL, atol=1e-15, what="log3")


def test_log3_near_pi_is_the_rotation_vector():
    rng = np.random.default_rng(1)
    for _ in range(50):
        axis = rng.normal(size=3)
        w = axis / np.linalg.norm(axis) * (np.pi - 10.0 ** rng.uniform(-9, -5))
        out = np.empty(3)
        linalg.log3(pin.exp3(w), out)
        assert_close(pin.exp3(out), pin.exp3(w), rtol=1e-9, what="exp(log3(R)) = R near pi")


@SETTINGS
@given(seed=seeds, n=st.sampled_from([3, 6, 7]))
def test_cholesky_solve_and_jacobi_match_lapack(seed, n):
    rng = np.random.default_rng(seed)
    a = _spd(rng, n)
    b = rng.normal(size=(n, 6))
    low = np.empty((n, n))
    assert linalg.cholesky(a, n, low)
    x = b.copy()
    linalg.cholesky_solve(low, n, x, 6)
    assert_close(x, lapack.dposv(a, b)[1], rtol=1e-9, what="Cholesky solve (cond 1e3)")
    w, v, work = np.empty(n), np.empty((n, n)), np.empty((n, n))
    linalg.symmetric_eigen(a, n, w, v, work)
    assert_close(np.sort(w), lapack.dsyev(a)[0], rtol=RTOL, what="eigenvalues")
    assert_close(v.T @ v, np.eye(n), rtol=RTOL, what="orthonormal eigenvectors")
    assert_close((v * w) @ v.T, a, rtol=RTOL, what="reconstruction")
    assert not linalg.cholesky(a - 2 * np.eye(n) * np.abs(a).max() * n, n, low), "indefinite matrix accepted"


@SETTINGS
@given(seed=seeds)
def test_damping_kernel_matches_numpy(seed):
    rng = np.random.default_rng(seed)
    lam_inv = _spd(rng, 6, 1e2) * rng.uniform(0.05, 5.0)
    k = np.r_[rng.uniform(200, 1000, 3), np.full(3, rng.uniform(10, 100))]
    d = np.empty((6, 6))
    assert double_diagonalization(lam_inv, k, 0.707, d)
    assert_close(d, double_diagonalization_damping(lam_inv, k, 0.707), rtol=RTOL, what="damping")
    assert not double_diagonalization(-lam_inv, k, 0.707, d)


@SETTINGS
@given(seed=seeds)
def test_tcp_kinematics_matches_pinocchio_frame(loop, seed):
    rng = np.random.default_rng(seed)
    views = loop.controller.views
    q, qd = _random_state(loop, rng)
    views.evaluate(q, qd)
    pos, rot, jac = np.empty(3), np.empty((3, 3)), np.empty((6, 10))
    tcp_kinematics(
        views.joint_jacobians, views.joint_rotation, views.joint_translation, views.frame_placement, pos, rot, jac
    )
    data = views.model.createData()  # Pinocchio's own evaluation: the oracle of the compiled terms
    pin.computeJointJacobians(views.model, data, q)
    placement = pin.updateFramePlacement(views.model, data, views.frame_id)
    ref_jac = pin.getFrameJacobian(views.model, data, views.frame_id, pin.LOCAL_WORLD_ALIGNED)
    assert_close(pos, placement.translation, rtol=RTOL, what="TCP position")
    assert_close(rot, placement.rotation, rtol=RTOL, what="TCP rotation")
    assert_close(jac, ref_jac, rtol=RTOL, what="TCP Jacobian")


def _pair(mode: MotionMode, coriolis: bool = True) -> tuple[ClosedLoop, NumpyImpedanceController]:
    loop = ClosedLoop(controller=ControllerParams(compensate_coriolis=coriolis))
    oracle = NumpyImpedanceController(loop.controller.terms.model, loop.controller.params)
    for ctrl in (loop.controller, oracle):
        ctrl.reset(loop.plant.q, MotionMode.MANIPULATION)
        if mode == MotionMode.LOCOMOTION:  # mid-blend: gains between the two modes
            ctrl.set_mode(MotionMode.LOCOMOTION, loop.plant.q)
            for _ in range(37):
                ctrl.advance_blend()
    return loop, oracle


@pytest.fixture(scope="module")
def pairs() -> dict:
    return {(mode, c): _pair(mode, c) for mode in MotionMode for c in (True, False)}


FIELDS = (
    "arm_torque",
    "base_velocity",
    "wrench",
    "position",
    "rotation",
    "twist",
    "base_torque",
    "requested_torque",
    "damping_diag",
)


@SETTINGS
@given(seed=seeds, mode=st.sampled_from(list(MotionMode)), coriolis=st.booleans())
def test_impedance_kernel_matches_its_numpy_twin(pairs, seed, mode, coriolis):
    """Random (q, qd), target, stiffness, secondary-task rest pose and base velocity: every output to 1e-10
    (:data:`CONTROLLER_RTOL`)."""
    loop, oracle = pairs[mode, coriolis]
    kern = loop.controller
    rng = np.random.default_rng(seed)
    q, qd = _random_state(loop, rng)
    x_d = loop.tcp_pose()[0] + rng.normal(0, 0.05, 3)
    rot_d = pin.exp3(rng.normal(0, 0.3, 3))
    k = rng.uniform(200, 1000, 3)
    q0 = q + rng.normal(0, 0.2, 10)
    v0 = rng.normal(0, 0.2, 3)
    for ctrl in (kern, oracle):
        ctrl.q0 = q0
        ctrl.base.velocity = v0.copy()
    got = kern.compute(q, qd, x_d, rot_d, k)
    want = oracle.compute(q, qd, x_d, rot_d, k)
    for f in FIELDS:
        assert_close(getattr(got, f), getattr(want, f), rtol=CONTROLLER_RTOL, atol=1e-300, what=f)
    np.testing.assert_array_equal(got.saturated, want.saturated)
    assert_close(kern.base.velocity, oracle.base.velocity, rtol=CONTROLLER_RTOL, what="base velocity state")


def test_saturation_is_the_oracles():
    loop, oracle = _pair(MotionMode.MANIPULATION)
    x0, r0 = loop.tcp_pose()
    args = (loop.plant.q, loop.plant.qd, x0 + np.array([0.0, 0.0, -0.5]), r0, np.full(3, 1000.0))
    got, want = loop.controller.compute(*args), oracle.compute(*args)
    assert got.saturated.any()
    np.testing.assert_array_equal(got.saturated, want.saturated)
    assert_close(got.arm_torque, want.arm_torque, rtol=RTOL, what="saturated torque")
    assert loop.controller.saturation_count == oracle.saturation_count == 1


def test_closed_loop_kernel_follows_the_numpy_closed_loop():
    """2 s pressing on the table and moving: kernel and NumPy closed loops stay within 1e-9 of each other.

    With a constant friction coefficient: under the Stribeck law this drag (5 cm/s at 500 N/m) sticks and slips
    (60 stick phases in its last 1.5 s),
    and each stick-slip transition turns the controllers' last-bit differences into a different trajectory
    (1e-6 rad after 2 s), which says nothing about the controllers."""
    from vicbench.robot.scene_params import SceneParams

    scene = SceneParams(stribeck_friction=False)
    a, b = ClosedLoop(scene), ClosedLoop(scene, controller_class=NumpyImpedanceController)
    x0, r0 = a.tcp_pose()
    for i in range(2000):
        x_d = np.array([x0[0] - 5e-5 * i, x0[1], a.plant.table_height - 0.03])
        oa, ob = a.tick(x_d, r0, np.full(3, 500.0)), b.tick(x_d, r0, np.full(3, 500.0))
    assert a.plant.in_contact()
    assert_close(a.plant.q, b.plant.q, rtol=1e-9, what="configuration after 2 s")
    assert_close(oa.arm_torque, ob.arm_torque, rtol=1e-9, what="torque after 2 s")


@SETTINGS
@given(seed=seeds)
def test_observer_kernel_matches_numpy_observer(seed):
    """From a random state, 20 random updates: the residual, wrench and force estimate to 1e-12."""
    rng = np.random.default_rng(seed)
    loop = _OBS_LOOP
    model = loop.controller.terms.model
    a = MomentumObserver(model, gain=float(rng.uniform(10, 500)))
    b = NumpyMomentumObserver(model, gain=a.gain)
    q, qd = _random_state(loop, rng)
    a.reset(q, qd)
    b.reset(q, qd)
    for _ in range(20):
        q = q + 1e-3 * qd
        qd = qd + rng.normal(0, 0.05, 10)
        tau = rng.normal(0, 10, 7)
        fa, fb = a.update(q, qd, tau, 1e-3), b.update(q, qd, tau, 1e-3)
        assert_close(a.residual, b.residual, rtol=RTOL, what="residual")
        assert_close(a.wrench, b.wrench, rtol=RTOL, what="wrench")
        assert_close(fa, fb, rtol=RTOL, what="force estimate")
    b.terms.update(q, qd)
    assert_close(a.tcp[:3], b.terms.position, rtol=RTOL, what="TCP position at the new state")
    assert_close(a.tcp[3:], b.terms.jacobian[:3] @ qd, rtol=RTOL, what="TCP velocity at the new state")


_OBS_LOOP = ClosedLoop()


@SETTINGS
@given(
    seed=seeds,
    energy=st.one_of(st.floats(0.0, 2.0), st.just(0.4), st.just(1.0)),
    port=st.sampled_from(["corrected", "paper_printed"]),
)
def test_tank_kernel_is_bit_for_bit_the_energy_tank(seed, energy, port):
    rng = np.random.default_rng(seed)
    params = TankParams(T_max=1.0) if rng.random() < 0.5 else TankParams()
    tank = EnergyTank(params, port=port)
    tank.reset(energy)
    k, e, xd = rng.uniform(200, 1000, 3), rng.normal(0, 0.02, 3), rng.normal(0, 0.1, 3)
    d = 2 * 0.707 * np.sqrt(rng.uniform(200, 1000, 3))
    t_max = np.inf if params.T_max is None else params.T_max
    k_min = np.array(params.k_min)
    corrected = port == "corrected"
    # eq. (16)'s diagonal: the matrix kernel gives the diagonal form bit for bit
    got = tank_advance(energy, k, e, xd, np.diag(d).reshape(-1), k_min, params.eps, t_max, corrected, 1e-3)
    assert got == tank.advance(k, e, xd, d, 1e-3)
    # a full (applied) damping matrix: its whole quadratic form
    a = rng.normal(0.0, 10.0, (3, 3))
    full = a @ a.T + np.diag(d)
    tank.reset(energy)
    got = tank_advance(energy, k, e, xd, full.reshape(-1), k_min, params.eps, t_max, corrected, 1e-3)
    assert got == tank.advance(k, e, xd, full, 1e-3)


def _packed(inst) -> np.ndarray:
    e, xd, fd, kp, t, dt = inst
    return np.array([*e, *xd, *fd, *kp, t, dt], dtype=float)


_CODES = {"optimal": 0, "tank_depleted": 1, "infeasible_relaxed": 2}
_TAGS = {"none": 0, "k_min": 1, "k_max": 2, "f_min": 3, "f_max": 4}

vec3 = st.tuples(*[st.floats(-0.2, 0.2)] * 3)


@settings(max_examples=300, deadline=None)
@given(
    e=vec3,
    xd=st.tuples(*[st.floats(-1.0, 1.0)] * 3),
    fd=st.tuples(*[st.floats(-80.0, 80.0)] * 3),
    kp=st.tuples(*[st.floats(0.0, 1500.0)] * 3),
    t=st.one_of(st.floats(0.0, 2.0), st.floats(0.4, 0.4000001)),
    dt=st.sampled_from([1e-3, 2e-2, 0.5]),
    damping=st.one_of(st.none(), st.tuples(*[st.floats(-60.0, 60.0)] * 3)),
    t_max=st.sampled_from([None, 0.9]),
)
def test_exact_qp_kernel_is_bit_for_bit_its_python_oracle(e, xd, fd, kp, t, dt, damping, t_max):
    """ExactSolver.solve (the compiled kernel, what OS runs) == the same algorithm on Python floats."""
    params = StiffnessQPParams(T_max=t_max)
    got = ExactSolver(params).solve(e, xd, fd, kp, t, dt, damping_force=damping)
    ref = PythonExactSolver(params).solve(e, xd, fd, kp, t, dt, damping_force=damping)
    assert got == ref  # every field, floats compared exactly
    assert type(got.k[0]) is float and got.solver == "exact"
    out = np.empty(exact_qp.O_SIZE)
    ExactSolver(params).solve_packed(_packed((e, xd, fd, kp, t, dt)), out)
    if damping is None:
        assert tuple(out[0:3]) == ref.k
        assert int(out[exact_qp.O_STATUS]) == _CODES[ref.status.value]
        assert tuple(int(a) for a in out[4:7]) == tuple(_TAGS[a.value] for a in ref.active)
        assert bool(out[exact_qp.O_TANK_ACTIVE]) == ref.tank_active
        assert (out[exact_qp.O_ENERGY], out[exact_qp.O_COST], out[exact_qp.O_LAM]) == (
            ref.energy,
            ref.cost,
            ref.tank_multiplier,
        )


def test_exact_qp_batch_covers_every_branch_and_checks_inputs():
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "bench_qp", os.path.join(os.path.dirname(__file__), "..", "experiments", "bench_qp.py")
    )
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    insts = bench.realistic_instances(3000, 7)
    solver = ExactSolver(StiffnessQPParams(T_max=0.9))
    outs = solver.solve_many(np.array([_packed(i) for i in insts]))
    oracle = PythonExactSolver(StiffnessQPParams(T_max=0.9))
    for inst, o in zip(insts, outs, strict=True):
        assert tuple(o[0:3]) == solver.solve(*inst).k == oracle.solve(*inst).k
    assert outs[:, exact_qp.O_TANK_ACTIVE].sum() > 10  # the tank row binds on some instances
    bad = np.array([_packed(insts[0]), _packed(insts[1])])
    bad[1, 12] = -1.0
    with pytest.raises(Exception, match=r"x\[1\]: T_prev"):
        solver.solve_many(bad)


def test_kernels_import_and_cache_when_numbas_cache_dir_is_not_writable(tmp_path):
    """``NUMBA_CACHE_DIR`` unusable (below a regular file): vicbench falls back to the next writable candidate."""
    blocker = tmp_path / "not_a_dir"
    blocker.write_text("")
    script = textwrap.dedent(
        """
        import numpy as np
        from vicbench.kernels import jit
        from vicbench.kernels.tank import tank_advance
        assert jit.CACHE_DIR is not None and "not_a_dir" not in str(jit.CACHE_DIR), jit.CACHE_DIR
        k = np.full(3, 300.0); e = np.full(3, 0.01); xd = np.full(3, 0.1); d = np.eye(3).reshape(-1) * 10.0
        print(repr(tank_advance(0.5, k, e, xd, d, np.full(3, 200.0), 0.4, np.inf, True, 1e-3)))
        """
    )
    env = {**os.environ, "NUMBA_CACHE_DIR": str(blocker / "numba")}
    res = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    expected = EnergyTank(TankParams()).advance(np.full(3, 300.0), np.full(3, 0.01), np.full(3, 0.1), [10.0] * 3, 1e-3)
    assert float(res.stdout.strip()) == expected


def test_kernels_compile_in_memory_when_no_cache_directory_is_writable(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert jit.first_writable([blocker / "a", blocker / "b" / "c"]) is None
    assert jit.first_writable([blocker / "a", tmp_path / "ok"]) == tmp_path / "ok"
    monkeypatch.setattr(jit, "CACHE_DIR", None)

    def twice_plus(x, y):
        return 2.0 * x + y

    compiled = jit.kernel(twice_plus)
    assert compiled(1.5, 0.25) == 3.25
    assert type(compiled._cache).__name__ == "NullCache"  # compiled without an on-disk cache


def test_double_diagonalisation_oracle_itself_damps_every_mode():
    """The oracle's own check (so the kernel is compared with something proven): modal damping 2 zeta sqrt(w)."""
    rng = np.random.default_rng(5)
    lam = _spd(rng, 6, 50.0)
    k = rng.uniform(50, 1000, 6)
    d = np.empty((6, 6))
    double_diagonalization(np.linalg.inv(lam), k, 0.707, d)
    w, v = scipy.linalg.eigh(np.diag(k), lam)
    assert_close(v.T @ d @ v, np.diag(2 * 0.707 * np.sqrt(w)), rtol=1e-9, what="modal damping")


def test_every_kernel_declares_its_oracle_and_the_twins_are_named_after_it():
    from vicbench import kernels

    root = Path(__file__).resolve().parents[1]
    # jit compiles, tiers and interpreted choose how the kernels run: none is a kernel
    not_kernels = {"__init__", "jit", "interpreted", "tiers"}
    modules = {p.stem for p in (root / "vicbench" / "kernels").glob("*.py")} - not_kernels
    assert set(kernels.ORACLES) == modules
    for kernel, oracles in kernels.ORACLES.items():
        for oracle in oracles:
            if "/" in oracle:  # a twin in this repository
                assert (root / oracle).is_file(), oracle
                if kernel != "env_tick":  # the whole tick's oracle is the twins of its two parts
                    assert Path(oracle).stem.endswith(kernel), f"{oracle} is not named as the twin of {kernel}"


def test_scratch_arrays_are_stack_arrays_like_numpy_empty():
    """``kernels.scratch``: the shape, dtype and strides of ``np.empty`` of the literal shape, one slot per call
    site (two arrays never share memory), and a shape that is not a literal is refused at compile time."""
    import numba

    from vicbench.kernels.scratch import empty1, empty2, empty3

    @numba.njit(cache=False)
    def fill() -> tuple:
        a = empty1(4)
        b = empty2(3, 5)
        c = empty3(2, 3, 4)
        d = empty2(3, 5)
        for i in range(4):
            a[i] = i
        for i in range(3):
            for j in range(5):
                b[i, j] = 10.0 * i + j
                d[i, j] = -1.0
        for i in range(2):
            for j in range(3):
                for k in range(4):
                    c[i, j, k] = 100.0 * i + 10.0 * j + k
        return a.copy(), b.copy(), c.copy(), d.copy(), b.strides, c.strides

    a, b, c, d, b_strides, c_strides = fill()
    np.testing.assert_array_equal(a, np.arange(4.0))
    np.testing.assert_array_equal(b, 10.0 * np.arange(3)[:, None] + np.arange(5)[None, :])
    np.testing.assert_array_equal(c, np.fromfunction(lambda i, j, k: 100.0 * i + 10.0 * j + k, (2, 3, 4)))
    np.testing.assert_array_equal(d, np.full((3, 5), -1.0))  # its own memory: writing d left b alone
    assert b_strides == np.empty((3, 5)).strides and c_strides == np.empty((2, 3, 4)).strides

    @numba.njit(cache=False)
    def runtime_shape(n: int) -> float:
        return empty1(n)[0]

    with pytest.raises(numba.core.errors.TypingError):
        runtime_shape(3)
