"""Closed-loop behaviour of the whole-body impedance controller on the MuJoCo plant."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from helpers import assert_close

from vicbench.closed_loop import ClosedLoop
from vicbench.control.damping import double_diagonalization_damping
from vicbench.control.modes import ModeParams, MotionMode
from vicbench.control.params import ControllerParams
from vicbench.control.whole_body import (
    null_space_projector,
    paper_printed_null_space,
    resolve_torque,
    weight_times_inverse_inertia,
)
from vicbench.errors import ConfigError

K500 = np.full(3, 500.0)


def _run(loop: ClosedLoop, x_d, rot_d, k, n: int) -> np.ndarray:
    traj = np.empty((n, 3))
    for i in range(n):
        out = loop.tick(x_d, rot_d, k)
        traj[i] = out.position
    return traj


def _min_jerk(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return 10 * s**3 - 15 * s**4 + 6 * s**5


@pytest.fixture(scope="module")
def loop() -> ClosedLoop:
    return ClosedLoop()


def test_holding_a_pose_drifts_less_than_1mm_in_5s(loop):
    loop.reset()
    x0, r0 = loop.tcp_pose()
    traj = _run(loop, x0, r0, K500, 5000)
    drift = np.linalg.norm(traj - x0, axis=1).max()
    assert drift < 1e-3, f"drift {drift * 1e3:.3f} mm"
    assert loop.controller.saturation_count == 0


@pytest.mark.parametrize(("zeta", "lo", "hi"), [(0.707, 0.005, 0.08), (0.4, 0.12, 0.35), (1.0, -0.01, 0.01)])
def test_step_response_overshoot_matches_damping_ratio(zeta, lo, hi):
    """5 cm step in x_d: the overshoot follows zeta (1-DoF: exp(-pi zeta / sqrt(1 - zeta^2))) and it settles."""
    loop = ClosedLoop(controller=ControllerParams(damping_ratio=zeta))
    x0, r0 = loop.tcp_pose()
    target = x0 + np.array([0.05, 0.0, 0.0])
    traj = _run(loop, target, r0, K500, 3000)
    overshoot = (traj[:, 0].max() - target[0]) / 0.05
    assert lo <= overshoot <= hi, f"zeta={zeta}: overshoot {overshoot:.3%} outside [{lo:.1%}, {hi:.1%}]"
    assert abs(traj[-1, 0] - target[0]) < 5e-4, "did not settle within 0.5 mm in 3 s"
    assert np.abs(traj[-1, 1:] - x0[1:]).max() < 1e-3, "cross-axis error after the step"


def test_quasi_static_contact_force_equals_k_times_e():
    """x_d 5 cm below the table top, k_z = 500: MuJoCo's contact force = k_z e_z within 10 %."""
    loop = ClosedLoop()
    x0, r0 = loop.tcp_pose()
    table = loop.plant.table_height
    x_d = np.array([x0[0], x0[1], table - 0.05])
    out = None
    for _ in range(2500):
        out = loop.tick(x_d, r0, K500)
    assert loop.plant.in_contact()
    f = loop.plant.contact_force()
    e = out.position - x_d
    assert f[2] > 15.0
    assert abs(f[2] - 500.0 * e[2]) <= 0.1 * 500.0 * e[2], f"F_z {f[2]:.2f} vs k e_z {500 * e[2]:.2f}"
    # Sign convention (docs/design.md sec. 1): in contact e_z > 0 and F_ext,z > 0.
    assert e[2] > 0


@pytest.mark.parametrize(
    ("mode", "lo", "hi"), [(MotionMode.LOCOMOTION, 0.6, 1.01), (MotionMode.MANIPULATION, 0.0, 0.2)]
)
def test_motion_modes_distribute_a_40cm_move(mode, lo, hi):
    loop = ClosedLoop()
    loop.reset(mode=mode)
    x0, r0 = loop.tcp_pose()
    b0 = loop.plant.q[:2].copy()
    n = 4000
    for i in range(n + 2000):
        loop.tick(x0 + np.array([0.0, 0.4 * _min_jerk(i / n), 0.0]), r0, K500)
    moved = loop.plant.tcp_position - x0
    assert abs(np.linalg.norm(moved) - 0.4) < 0.01
    share = np.linalg.norm(loop.plant.q[:2] - b0) / np.linalg.norm(moved)
    assert lo <= share <= hi, f"{mode.name}: base share {share:.2f}"


def _model_matrices(loop: ClosedLoop, rng: np.random.Generator):
    q = loop.plant.q + np.r_[0, 0, 0, rng.normal(0, 0.2, 7)]
    terms = loop.controller.terms
    terms.update(q, np.zeros(10))
    m = np.zeros((10, 10))
    m[:3, :3] = np.diag(loop.controller.params.base_mass)
    m[3:, 3:] = terms.symmetric_arm_inertia()
    return q, terms.jacobian.copy(), m


def test_null_space_projection_is_a_projector_and_force_free(loop, rng):
    p = loop.controller.params
    h = np.r_[np.full(3, p.manipulation.h_base), np.full(7, p.manipulation.h_arm)]
    for _ in range(5):
        _, jac, m = _model_matrices(loop, rng)
        m_inv = np.linalg.inv(m)
        s = weight_times_inverse_inertia(m_inv, h, m)
        n = null_space_projector(jac, m_inv, s)
        assert_close(n @ n, n, rtol=1e-9, what="N idempotent")
        lam = np.linalg.inv(jac @ m_inv @ jac.T)
        tau0 = rng.normal(0, 10, 10)
        assert_close(lam @ jac @ m_inv @ (n @ tau0), np.zeros(6), rtol=0, atol=1e-9, what="N tau0 force")
        f = rng.normal(0, 20, 6)
        tau = resolve_torque(jac, m_inv, s, f, tau0).tau
        assert_close(lam @ jac @ m_inv @ tau, f, rtol=1e-9, what="F realised")
        printed = paper_printed_null_space(jac, m_inv, s)
        assert np.abs(printed @ printed - printed).max() > 1.0, "the printed eq. (4) null space is not a projector"


def test_controller_fast_path_matches_general_eq4(rng):
    """The block-structured tick equals the general formula with the same secondary task."""
    loop = ClosedLoop()
    ctrl = loop.controller
    q = loop.plant.q + np.r_[0.01, -0.02, 0.03, rng.normal(0, 0.1, 7)]
    qd = rng.normal(0, 0.2, 10)
    x_d = loop.tcp_pose()[0] + np.array([0.02, -0.01, 0.03])
    out = ctrl.compute(q, qd, x_d, np.eye(3), np.array([300.0, 600.0, 900.0]))
    terms = ctrl.terms
    terms.update(q, qd)
    m = np.zeros((10, 10))
    m[:3, :3] = np.diag(ctrl.params.base_mass)
    m[3:, 3:] = terms.symmetric_arm_inertia()
    m_inv = np.linalg.inv(m)
    s = weight_times_inverse_inertia(m_inv, ctrl.weights, m)
    tau0 = -ctrl.params.manipulation.d0 * qd - ctrl.params.manipulation.k0 * (q - ctrl.q0)
    ref = resolve_torque(terms.jacobian, m_inv, s, out.wrench, tau0).tau
    assert_close(out.requested_torque, ref[3:] + terms.bias[3:], rtol=1e-9, what="arm torque")
    assert_close(out.base_torque, ref[:3], rtol=1e-9, atol=1e-12, what="base torque")


def test_secondary_task_does_not_change_the_end_effector_force(rng):
    """Same state, very different q0 (secondary task): the operational force Lambda J M^-1 tau is unchanged."""
    loop = ClosedLoop()
    ctrl = loop.controller
    q = loop.plant.q
    qd = rng.normal(0, 0.1, 10)
    x_d = loop.tcp_pose()[0] + np.array([0.0, 0.0, -0.03])
    forces = []
    for q0_shift in (np.zeros(10), rng.normal(0, 0.5, 10)):
        ctrl.reset(q)
        ctrl.q0 = q + q0_shift
        out = ctrl.compute(q, qd, x_d, loop.tcp_pose()[1], K500)
        terms = ctrl.terms
        terms.update(q, qd)
        m = np.zeros((10, 10))
        m[:3, :3] = np.diag(ctrl.params.base_mass)
        m[3:, 3:] = terms.symmetric_arm_inertia()
        tau = np.r_[out.base_torque, out.requested_torque - terms.bias[3:]]
        m_inv = np.linalg.inv(m)
        lam = np.linalg.inv(terms.jacobian @ m_inv @ terms.jacobian.T)
        forces.append(lam @ terms.jacobian @ m_inv @ tau)
    assert_close(forces[0], forces[1], rtol=1e-9, what="operational force with two secondary tasks")
    assert_close(forces[0], out.wrench, rtol=1e-9, what="operational force = impedance wrench")


def test_secondary_task_does_not_change_the_contact_force():
    """In closed loop, pressing on the table: K0 = 2 vs K0 = 40 gives the same contact force (1 %)."""
    forces = []
    for k0 in (2.0, 40.0):
        params = ControllerParams(manipulation=ModeParams(h_base=10.0, h_arm=2.0, k0=k0, d0=2 * np.sqrt(k0)))
        loop = ClosedLoop(controller=params)
        x0, r0 = loop.tcp_pose()
        x_d = np.array([x0[0], x0[1], loop.plant.table_height - 0.04])
        for _ in range(2500):
            loop.tick(x_d, r0, K500)
        forces.append(loop.plant.contact_force()[2])
    assert abs(forces[0] - forces[1]) <= 0.01 * abs(forces[0]), forces


def test_double_diagonalisation_damps_every_mode_with_zeta(rng):
    a = rng.normal(size=(6, 6))
    lam = a @ a.T + 6 * np.eye(6)
    k = rng.uniform(50, 1000, 6)
    d = double_diagonalization_damping(np.linalg.inv(lam), k, 0.707)
    assert_close(d, d.T, rtol=1e-12, what="D symmetric")
    # Generalised eigenvectors of (K, Lambda): V^T Lambda V = I, V^T K V = diag(w).
    import scipy.linalg

    w, v = scipy.linalg.eigh(np.diag(k), lam)
    assert_close(v.T @ d @ v, np.diag(2 * 0.707 * np.sqrt(w)), rtol=1e-9, what="modal damping")
    assert_close(
        double_diagonalization_damping(np.array([[1 / 3.0]]), np.array([400.0]), 0.5),
        [[2 * 0.5 * np.sqrt(400.0 * 3.0)]],
        rtol=1e-12,
        what="scalar 2 zeta sqrt(k m)",
    )


def test_mode_switch_mid_motion_has_no_torque_jump():
    """Switching manipulation -> locomotion while moving: the torque rate stays within Franka's 1000 N m/s."""
    rates = {}
    for blend in (0.1, 0.0):
        loop = ClosedLoop(controller=ControllerParams(mode_blend_time=blend))
        x0, r0 = loop.tcp_pose()
        taus, base = [], []
        for i in range(2200):
            if i == 1500:
                loop.set_mode(MotionMode.LOCOMOTION)
            out = loop.tick(x0 + np.array([0.0, 5e-5 * i, 0.0]), r0, K500)
            taus.append(out.arm_torque)
            base.append(out.base_torque)
        d_arm = np.abs(np.diff(np.array(taus), axis=0)).max(axis=1)
        d_base = np.abs(np.diff(np.array(base), axis=0)).max(axis=1)
        rates[blend] = (d_arm[1490:1800].max(), d_base[1490:1800].max(), d_arm[1000:1490].max())
        assert loop.controller.mode == MotionMode.LOCOMOTION
    arm, base_jump, before = rates[0.1]
    assert arm < 0.1, f"arm torque changed {arm:.3f} N m in one 1 ms tick (limit 1 N m per tick)"
    assert before < 0.01  # the motion itself is smooth
    # The blend is what keeps it smooth: an instantaneous switch jumps far more.
    assert rates[0.0][1] > 10 * base_jump and rates[0.0][0] > 10 * arm


def test_torque_saturation_is_reported():
    loop = ClosedLoop()
    x0, r0 = loop.tcp_pose()
    out = loop.tick(x0 + np.array([0.0, 0.0, -0.5]), r0, np.full(3, 1000.0))
    assert out.saturated.any()
    limits = np.array(loop.controller.params.torque_limits)
    assert np.all(np.abs(out.arm_torque) <= limits + 1e-12)
    assert loop.controller.saturation_count == 1


def test_params_are_validated_with_the_field_name():
    with pytest.raises(ConfigError, match=r"ControllerParams\.damping_ratio"):
        ControllerParams(damping_ratio=-1.0)
    with pytest.raises(ConfigError, match=r"ControllerParams\.base_mass"):
        ControllerParams(base_mass=(1.0, 0.0, 1.0))
    with pytest.raises(ConfigError, match=r"ModeParams\.h_arm"):
        ModeParams(h_arm=0.0)
    with pytest.raises(ConfigError, match=r"ControllerParams\.dt"):
        ClosedLoop(controller=dataclasses.replace(ControllerParams(), dt=0.002))
