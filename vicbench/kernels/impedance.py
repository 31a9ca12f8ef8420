"""One tick of the weighted whole-body Cartesian impedance law, compiled.

Oracle: :class:`vicbench.control.numpy_impedance.NumpyImpedanceController`
(today's NumPy/LAPACK tick; the general eq. (4) of
:mod:`vicbench.control.whole_body` in turn checks that). Same algebra, same
order, same inputs:

* TCP pose and Jacobian from the joint-level model terms (:mod:`vicbench.kernels.kinematics`);
* ``X_a = M_a^-1 J_a^T``, ``G_b = J_b M_v^-1 J_b^T``, ``G_a = J_a X_a``, ``Lambda^-1 = G_b + G_a``,
  ``Lambda_W^-1 = G_b / h_b^2 + G_a / h_a^2`` (H uniform per block);
* ``F = -K e - D xd`` with ``e = [x - x_d; log(R R_d^T)]`` and D by double diagonalisation;
* eq. (4), corrected: ``tau = tau0 + S J^T Lambda_W (Lambda^-1 F - J M^-1 tau0)``;
* arm torque with ``C qd + g`` (or ``g``) compensation, saturated; base velocity
  from the virtual mass-damper, clipped.

Layouts of the flat parameter, gain and output arrays are the ``P_*``, ``G_*``
and ``O_*`` offsets below (one array each keeps the call cheap from Python).
"""

from __future__ import annotations

import numpy as np

from vicbench.kernels.damping import double_diagonalization
from vicbench.kernels.jit import kernel
from vicbench.kernels.kinematics import tcp_kinematics
from vicbench.kernels.linalg import cholesky, cholesky_solve, log3
from vicbench.kernels.scratch import empty1, empty2

# parameters (constant per controller)
P_ROT_K = 0
P_ZETA = 1
P_COMPENSATE_C = 2
P_BASE_MASS_INV = 3
P_BASE_A = 6
P_BASE_B = 9
P_BASE_VEL_LIMIT = 12
P_TAU_LIMIT = 15
P_FRAME = 22
P_SIZE = 34

# gains (change with the mode blend)
G_SIGMA = 0
G_K0 = 10
G_D0 = 20
G_Q0 = 30
G_SIZE = 40

# outputs
O_ARM = 0
O_BASE_VEL = 7
O_WRENCH = 10
O_SATURATED = 16
O_POS = 23
O_ROT = 26
O_TWIST = 35
O_BASE_TAU = 41
O_REQUESTED = 44
O_DAMPING = 51
O_ANY_SATURATED = 57
O_DAMPING_T = 58  # the translational block of D (3 x 3, row-major)
O_SIZE = 67

# status codes
OK = 0
ARM_INERTIA_NOT_PD = 1
WEIGHTED_INERTIA_SINGULAR = 2
DAMPING_NOT_PD = 3


@kernel
def impedance_tick(
    m: np.ndarray,
    nle: np.ndarray,
    g: np.ndarray,
    j_world: np.ndarray,
    rot_joint: np.ndarray,
    pos_joint: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    x_d: np.ndarray,
    rot_d: np.ndarray,
    k3: np.ndarray,
    par: np.ndarray,
    gains: np.ndarray,
    base_vel: np.ndarray,
    out: np.ndarray,
    ctrl: np.ndarray,
    act: np.ndarray,
) -> int:
    """One control tick; fills ``out``, advances ``base_vel`` and writes ``ctrl[act]`` (arm then base) if given.

    ``m``, ``nle``, ``g``, ``j_world``, ``rot_joint``, ``pos_joint``: the model's M, C qd + g, g, joint
    Jacobians (world) and the TCP parent joint's pose at (q, qd); ``q``, ``qd``: the first 10 entries are
    read. Returns a status code (``OK`` or the failure).
    """
    pos = empty1(3)
    rot = empty2(3, 3)
    jac = empty2(6, 10)
    tcp_kinematics(j_world, rot_joint, pos_joint, par[P_FRAME : P_FRAME + 12], pos, rot, jac)

    twist = empty1(6)
    for i in range(6):
        acc = 0.0
        for c in range(10):
            acc += jac[i, c] * qd[c]
        twist[i] = acc

    # X_a = M_a^-1 J_a^T (7 x 6)
    low = empty2(7, 7)
    m_a = m[3:, 3:]
    if not cholesky(m_a, 7, low):
        return ARM_INERTIA_NOT_PD
    x_a = empty2(7, 6)
    for i in range(7):
        for c in range(6):
            x_a[i, c] = jac[c, 3 + i]
    cholesky_solve(low, 7, x_a, 6)

    # J_b M_v^-1 (6 x 3), G_b, G_a, Lambda^-1, Lambda_W^-1
    jb_minv = empty2(6, 3)
    for i in range(6):
        for c in range(3):
            jb_minv[i, c] = jac[i, c] * par[P_BASE_MASS_INV + c]
    s_b = gains[G_SIGMA]
    s_a = gains[G_SIGMA + 3]
    lambda_inv = empty2(6, 6)
    lambda_w_inv = empty2(6, 6)
    for i in range(6):
        for j in range(6):
            gb = 0.0
            for c in range(3):
                gb += jb_minv[i, c] * jac[j, c]
            ga = 0.0
            for c in range(7):
                ga += jac[i, 3 + c] * x_a[c, j]
            lambda_inv[i, j] = gb + ga
            lambda_w_inv[i, j] = s_b * gb + s_a * ga

    # Impedance wrench with double-diagonalisation damping
    err = empty1(6)
    for i in range(3):
        err[i] = pos[i] - x_d[i]
    r_err = empty2(3, 3)
    for i in range(3):
        for j in range(3):
            r_err[i, j] = rot[i, 0] * rot_d[j, 0] + rot[i, 1] * rot_d[j, 1] + rot[i, 2] * rot_d[j, 2]
    log3(r_err, err[3:])
    k = empty1(6)
    for i in range(3):
        k[i] = k3[i]
        k[3 + i] = par[P_ROT_K]
    damping = empty2(6, 6)
    if not double_diagonalization(lambda_inv, k, par[P_ZETA], damping):
        return DAMPING_NOT_PD
    wrench = empty1(6)
    for i in range(6):
        acc = 0.0
        for j in range(6):
            acc += damping[i, j] * twist[j]
        wrench[i] = -k[i] * err[i] - acc

    # Eq. (4), corrected
    tau0 = empty1(10)
    for i in range(10):
        tau0[i] = -gains[G_D0 + i] * qd[i] - gains[G_K0 + i] * (q[i] - gains[G_Q0 + i])
    rhs = empty2(6, 1)
    for i in range(6):
        acc = 0.0
        for j in range(6):
            acc += lambda_inv[i, j] * wrench[j]
        for c in range(3):
            acc -= jb_minv[i, c] * tau0[c]
        for c in range(7):
            acc -= x_a[c, i] * tau0[3 + c]
        rhs[i, 0] = acc
    low6 = empty2(6, 6)
    if not cholesky(lambda_w_inv, 6, low6):
        return WEIGHTED_INERTIA_SINGULAR
    cholesky_solve(low6, 6, rhs, 1)
    tau = empty1(10)
    for c in range(10):
        acc = 0.0
        for i in range(6):
            acc += jac[i, c] * rhs[i, 0]
        tau[c] = tau0[c] + gains[G_SIGMA + c] * acc

    # Arm torque (compensated, saturated) and base velocity
    compensate = par[P_COMPENSATE_C] != 0.0
    any_sat = False
    for i in range(7):
        req = tau[3 + i] + (nle[3 + i] if compensate else g[3 + i])
        lim = par[P_TAU_LIMIT + i]
        out[O_REQUESTED + i] = req
        sat = abs(req) > lim
        out[O_SATURATED + i] = 1.0 if sat else 0.0
        any_sat = any_sat or sat
    for i in range(7):
        req = out[O_REQUESTED + i]
        if any_sat:
            lim = par[P_TAU_LIMIT + i]
            req = min(max(req, -lim), lim)
        out[O_ARM + i] = req
    for i in range(3):
        lim = par[P_BASE_VEL_LIMIT + i]
        v = par[P_BASE_A + i] * base_vel[i] + par[P_BASE_B + i] * tau[i]
        v = min(max(v, -lim), lim)
        base_vel[i] = v
        out[O_BASE_VEL + i] = v
        out[O_BASE_TAU + i] = tau[i]
    out[O_ANY_SATURATED] = 1.0 if any_sat else 0.0
    for i in range(6):
        out[O_WRENCH + i] = wrench[i]
        out[O_TWIST + i] = twist[i]
        out[O_DAMPING + i] = damping[i, i]
    for i in range(3):
        for j in range(3):
            out[O_DAMPING_T + 3 * i + j] = damping[i, j]
    for i in range(3):
        out[O_POS + i] = pos[i]
        for j in range(3):
            out[O_ROT + 3 * i + j] = rot[i, j]
    if act.shape[0] == 10:
        for i in range(7):
            ctrl[act[i]] = out[O_ARM + i]
        for i in range(3):
            ctrl[act[7 + i]] = out[O_BASE_VEL + i]
    return OK
