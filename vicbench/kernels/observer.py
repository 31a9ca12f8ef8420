"""The generalized-momentum observer's update, compiled (oracle:
:class:`vicbench.control.numpy_observer.NumpyMomentumObserver`).

With M, C, g at the state reached after the physics step (arm rows 3..9)::

    p = M[3:] qd,   beta = (C^T qd)[3:] - g[3:]
    I <- I + (tau + beta + r) dt,   r = K_o (p - p0 - I)
    (J_a J_a^T) F = J_a r           (least squares J_a^T F = r)

The TCP pose, its Jacobian and velocity at that state come out too (the
environment records them). State layout (``S_*``) and output layout (``O_*``)
are flat arrays.
"""

from __future__ import annotations

import numpy as np

from vicbench.kernels.jit import kernel
from vicbench.kernels.kinematics import tcp_kinematics
from vicbench.kernels.linalg import cholesky, cholesky_solve
from vicbench.kernels.scratch import empty1, empty2

# observer state
S_P0 = 0
S_INTEGRAL = 7
S_RESIDUAL = 14
S_WRENCH = 21
S_SIZE = 27

# outputs: TCP position and linear velocity at the new state
O_POS = 0
O_VEL = 3
O_SIZE = 6


@kernel
def momentum(m: np.ndarray, qd: np.ndarray, p: np.ndarray) -> None:
    """Arm rows of the generalized momentum: ``p = M[3:] qd`` (7,)."""
    for i in range(7):
        acc = 0.0
        for c in range(10):
            acc += m[3 + i, c] * qd[c]
        p[i] = acc


@kernel
def observer_update(
    m: np.ndarray,
    g: np.ndarray,
    ct_qd: np.ndarray,
    j_world: np.ndarray,
    rot_joint: np.ndarray,
    pos_joint: np.ndarray,
    frame: np.ndarray,
    qd: np.ndarray,
    tau: np.ndarray,
    gain: float,
    dt: float,
    state: np.ndarray,
    out: np.ndarray,
) -> bool:
    """Advance the observer ``state`` by ``dt`` under arm torque ``tau`` (7,); False if J_a J_a^T is singular.

    ``frame``: the TCP frame placement (12,), as in :func:`vicbench.kernels.kinematics.tcp_kinematics`.
    """
    pos = empty1(3)
    rot = empty2(3, 3)
    jac = empty2(6, 10)
    tcp_kinematics(j_world, rot_joint, pos_joint, frame, pos, rot, jac)
    p = empty1(7)
    momentum(m, qd, p)
    for i in range(7):
        beta = ct_qd[3 + i] - g[3 + i]
        integral = state[S_INTEGRAL + i] + (tau[i] + beta + state[S_RESIDUAL + i]) * dt
        state[S_INTEGRAL + i] = integral
    for i in range(7):
        state[S_RESIDUAL + i] = gain * (p[i] - state[S_P0 + i] - state[S_INTEGRAL + i])
    a = empty2(6, 6)
    b = empty2(6, 1)
    for i in range(6):
        for j in range(6):
            acc = 0.0
            for c in range(7):
                acc += jac[i, 3 + c] * jac[j, 3 + c]
            a[i, j] = acc
        acc = 0.0
        for c in range(7):
            acc += jac[i, 3 + c] * state[S_RESIDUAL + c]
        b[i, 0] = acc
    low = empty2(6, 6)
    if not cholesky(a, 6, low):
        return False
    cholesky_solve(low, 6, b, 1)
    for i in range(6):
        state[S_WRENCH + i] = b[i, 0]
    for i in range(3):
        out[O_POS + i] = pos[i]
        acc = 0.0
        for c in range(10):
            acc += jac[i, c] * qd[c]
        out[O_VEL + i] = acc
    return True
