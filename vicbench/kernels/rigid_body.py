"""The robot's rigid-body terms at (q, qd), compiled: what Pinocchio's ``computeAllTerms`` gives the tick.

Oracle: Pinocchio (``computeAllTerms``, ``computeCoriolisMatrix``): the joint placements, the joint
Jacobians in the world frame, the joint-space inertia M (composite rigid bodies), the bias ``C qd + g`` and
``g`` (recursive Newton-Euler), agree to rounding (``tests/test_rigid_body.py``). One more term Pinocchio
only gives through the whole Coriolis matrix: ``C^T qd``, which the momentum observer needs. For a C with
``dM/dt = C + C^T`` (Pinocchio's, the Christoffel one) it is the gradient of the kinetic energy,
``(C^T qd)_i = dT/dq_i = -(S_i x v_i) . H_i`` (``S_i`` the joint's axis and ``v_i`` its body's velocity,
world frame, ``H_i`` the momentum of the subtree it carries), computed here in O(n).

The model is a chain or tree of 1-DoF joints (prismatic or revolute about a local axis), described by flat
arrays built once from the Pinocchio model (:func:`vicbench.control.model_views.rigid_body_model`).
Spatial vectors are Pinocchio's: motion ``[v; w]`` (linear part at the world origin), force ``[f; n]``
(moment about the world origin).
"""

from __future__ import annotations

import math

import numpy as np

from vicbench.kernels.jit import kernel
from vicbench.kernels.scratch import empty1, empty2, empty3

MAX_JOINTS = 32
"""The most joints :func:`rigid_body_terms` takes (its scratch arrays are this size, on the stack)."""

# joint types
PRISMATIC = 0
REVOLUTE = 1


@kernel
def _rot_axis(axis: np.ndarray, angle: float, out: np.ndarray) -> None:
    """Rotation matrix about the unit ``axis`` by ``angle`` (Rodrigues)."""
    c = math.cos(angle)
    s = math.sin(angle)
    t = 1.0 - c
    x, y, z = axis[0], axis[1], axis[2]
    out[0, 0] = t * x * x + c
    out[0, 1] = t * x * y - s * z
    out[0, 2] = t * x * z + s * y
    out[1, 0] = t * x * y + s * z
    out[1, 1] = t * y * y + c
    out[1, 2] = t * y * z - s * x
    out[2, 0] = t * x * z - s * y
    out[2, 1] = t * y * z + s * x
    out[2, 2] = t * z * z + c


@kernel
def _inertia_times(mass: float, com: np.ndarray, inertia: np.ndarray, mo: np.ndarray, out: np.ndarray) -> None:
    """``out`` = Y motion: the world spatial inertia (mass, world com, world rotational inertia about the com)
    times the motion ``[v; w]``: ``[m (v + w x c); c x m (v + w x c) + I_c w]``."""
    cx, cy, cz = com[0], com[1], com[2]
    wx, wy, wz = mo[3], mo[4], mo[5]
    lx = mass * (mo[0] + (wy * cz - wz * cy))
    ly = mass * (mo[1] + (wz * cx - wx * cz))
    lz = mass * (mo[2] + (wx * cy - wy * cx))
    out[0] = lx
    out[1] = ly
    out[2] = lz
    out[3] = (cy * lz - cz * ly) + inertia[0, 0] * wx + inertia[0, 1] * wy + inertia[0, 2] * wz
    out[4] = (cz * lx - cx * lz) + inertia[1, 0] * wx + inertia[1, 1] * wy + inertia[1, 2] * wz
    out[5] = (cx * ly - cy * lx) + inertia[2, 0] * wx + inertia[2, 1] * wy + inertia[2, 2] * wz


@kernel
def _motion_cross(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """``a x b`` of two motions: ``[w_a x v_b + v_a x w_b; w_a x w_b]``."""
    vx, vy, vz, wx, wy, wz = a[0], a[1], a[2], a[3], a[4], a[5]
    bvx, bvy, bvz, bwx, bwy, bwz = b[0], b[1], b[2], b[3], b[4], b[5]
    out[0] = (wy * bvz - wz * bvy) + (vy * bwz - vz * bwy)
    out[1] = (wz * bvx - wx * bvz) + (vz * bwx - vx * bwz)
    out[2] = (wx * bvy - wy * bvx) + (vx * bwy - vy * bwx)
    out[3] = wy * bwz - wz * bwy
    out[4] = wz * bwx - wx * bwz
    out[5] = wx * bwy - wy * bwx


@kernel
def _force_cross(a: np.ndarray, f: np.ndarray, out: np.ndarray) -> None:
    """``a x* f`` of a motion and a force: ``[w x f; w x n + v x f]``."""
    vx, vy, vz, wx, wy, wz = a[0], a[1], a[2], a[3], a[4], a[5]
    fx, fy, fz, nx, ny, nz = f[0], f[1], f[2], f[3], f[4], f[5]
    out[0] = wy * fz - wz * fy
    out[1] = wz * fx - wx * fz
    out[2] = wx * fy - wy * fx
    out[3] = (wy * nz - wz * ny) + (vy * fz - vz * fy)
    out[4] = (wz * nx - wx * nz) + (vz * fx - vx * fz)
    out[5] = (wx * ny - wy * nx) + (vx * fy - vy * fx)


@kernel
def rigid_body_terms(
    jtype: np.ndarray,
    axis: np.ndarray,
    parent: np.ndarray,
    place_rot: np.ndarray,
    place_pos: np.ndarray,
    mass: np.ndarray,
    lever: np.ndarray,
    inertia: np.ndarray,
    gravity: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    joint_rot: np.ndarray,
    joint_pos: np.ndarray,
    jac: np.ndarray,
    m: np.ndarray,
    nle: np.ndarray,
    g: np.ndarray,
    ctqd: np.ndarray,
) -> None:
    """All the terms at (q, qd) for ``n = jtype.size`` joints, joint ``i``'s body parented to ``parent[i]``
    (-1: the world; parents come first), in place: ``joint_rot`` (n, 3, 3) / ``joint_pos`` (n, 3) the joint
    frames in the world, ``jac`` (6, n) the joint Jacobians (world), ``m`` (n, n), ``nle`` (n) = C qd + g,
    ``g`` (n), ``ctqd`` (n) = C^T qd."""
    n = jtype.size
    if n > MAX_JOINTS:
        raise ValueError("rigid_body_terms: more joints than MAX_JOINTS (32)")
    # scratch on the stack (every entry read below is written first); rows n.. unused
    rot = empty2(3, 3)
    r_q = empty2(3, 3)
    u = empty1(3)
    s = empty2(MAX_JOINTS, 6)  # joint axes (world motions)
    com = empty2(MAX_JOINTS, 3)
    iw = empty3(MAX_JOINTS, 3, 3)  # rotational inertia about the com, world
    for i in range(n):
        p = parent[i]
        # oMi = oMparent * placement * joint motion
        if p < 0:
            for a in range(3):
                for b in range(3):
                    joint_rot[i, a, b] = place_rot[i, a, b]
                joint_pos[i, a] = place_pos[i, a]
        else:
            for a in range(3):
                acc = joint_pos[p, a]
                for b in range(3):
                    acc += joint_rot[p, a, b] * place_pos[i, b]
                    r = 0.0
                    for c in range(3):
                        r += joint_rot[p, a, c] * place_rot[i, c, b]
                    rot[a, b] = r
                joint_pos[i, a] = acc
            for a in range(3):
                for b in range(3):
                    joint_rot[i, a, b] = rot[a, b]
        ax = axis[i]
        if jtype[i] == PRISMATIC:
            for a in range(3):
                acc = 0.0
                for b in range(3):
                    acc += joint_rot[i, a, b] * ax[b]
                joint_pos[i, a] += acc * q[i]
        else:
            _rot_axis(ax, q[i], r_q)
            for a in range(3):
                for b in range(3):
                    acc = 0.0
                    for c in range(3):
                        acc += joint_rot[i, a, c] * r_q[c, b]
                    rot[a, b] = acc
            for a in range(3):
                for b in range(3):
                    joint_rot[i, a, b] = rot[a, b]
        # world axis of the joint: revolute [p x u; u], prismatic [u; 0]
        for a in range(3):
            acc = 0.0
            for b in range(3):
                acc += joint_rot[i, a, b] * ax[b]
            u[a] = acc
        if jtype[i] == PRISMATIC:
            for a in range(3):
                s[i, a] = u[a]
                s[i, 3 + a] = 0.0
        else:
            px, py, pz = joint_pos[i, 0], joint_pos[i, 1], joint_pos[i, 2]
            s[i, 0] = py * u[2] - pz * u[1]
            s[i, 1] = pz * u[0] - px * u[2]
            s[i, 2] = px * u[1] - py * u[0]
            for a in range(3):
                s[i, 3 + a] = u[a]
        for a in range(6):
            jac[a, i] = s[i, a]
        # the body's com and rotational inertia in the world
        for a in range(3):
            acc = joint_pos[i, a]
            for b in range(3):
                acc += joint_rot[i, a, b] * lever[i, b]
            com[i, a] = acc
        for a in range(3):
            for b in range(3):
                acc = 0.0
                for c in range(3):
                    for d in range(3):
                        acc += joint_rot[i, a, c] * inertia[i, c, d] * joint_rot[i, b, d]
                iw[i, a, b] = acc

    # velocities, bias accelerations (RNEA with qdd = 0), gravity-only accelerations
    v = empty2(MAX_JOINTS, 6)
    acc_v = empty2(MAX_JOINTS, 6)
    acc_g = empty2(MAX_JOINTS, 6)
    f_v = empty2(MAX_JOINTS, 6)  # body forces of the bias terms
    f_g = empty2(MAX_JOINTS, 6)  # of gravity alone
    h = empty2(MAX_JOINTS, 6)  # body momenta
    tmp = empty1(6)
    tmp2 = empty1(6)
    sq = empty1(6)
    for i in range(n):
        p = parent[i]
        for a in range(6):
            sq[a] = s[i, a] * qd[i]
        for a in range(6):
            v[i, a] = (v[p, a] if p >= 0 else 0.0) + sq[a]
        _motion_cross(v[i], sq, tmp)
        for a in range(6):
            base = acc_v[p, a] if p >= 0 else (-gravity[a] if a < 3 else 0.0)
            acc_v[i, a] = base + tmp[a]
            acc_g[i, a] = acc_g[p, a] if p >= 0 else (-gravity[a] if a < 3 else 0.0)
        _inertia_times(mass[i], com[i], iw[i], v[i], h[i])
        _inertia_times(mass[i], com[i], iw[i], acc_v[i], tmp)
        _force_cross(v[i], h[i], tmp2)
        for a in range(6):
            f_v[i, a] = tmp[a] + tmp2[a]
        _inertia_times(mass[i], com[i], iw[i], acc_g[i], f_g[i])

    # backward: joint torques, subtree momenta, C^T qd; composite inertias for M
    for i in range(n - 1, -1, -1):
        acc1 = 0.0
        acc2 = 0.0
        for a in range(6):
            acc1 += s[i, a] * f_v[i, a]
            acc2 += s[i, a] * f_g[i, a]
        nle[i] = acc1
        g[i] = acc2
        _motion_cross(s[i], v[i], tmp)
        acc = 0.0
        for a in range(6):
            acc += tmp[a] * h[i, a]
        ctqd[i] = -acc
        p = parent[i]
        if p >= 0:
            for a in range(6):
                f_v[p, a] += f_v[i, a]
                f_g[p, a] += f_g[i, a]
                h[p, a] += h[i, a]

    # M by composite rigid bodies: M[i, j] = S_i . (Yc_j S_j) for i an ancestor of (or equal to) j
    cm = empty1(MAX_JOINTS)  # composite mass
    cc = empty2(MAX_JOINTS, 3)  # composite com * mass
    ci = empty3(MAX_JOINTS, 3, 3)  # composite rotational inertia about the world origin
    for i in range(n):
        cm[i] = mass[i]
        for a in range(3):
            cc[i, a] = mass[i] * com[i, a]
        c2 = com[i, 0] * com[i, 0] + com[i, 1] * com[i, 1] + com[i, 2] * com[i, 2]
        for a in range(3):
            for b in range(3):
                ci[i, a, b] = iw[i, a, b] + mass[i] * ((c2 if a == b else 0.0) - com[i, a] * com[i, b])
    for i in range(n - 1, -1, -1):
        p = parent[i]
        if p >= 0:
            cm[p] += cm[i]
            for a in range(3):
                cc[p, a] += cc[i, a]
                for b in range(3):
                    ci[p, a, b] += ci[i, a, b]
    for i in range(n):
        for j in range(n):
            m[i, j] = 0.0  # joints on different branches do not couple
    f = empty1(6)
    for j in range(n):
        # f = Yc_j S_j with Yc about the origin: [m v + w x (m c); (m c) x v + I_o w]
        vx, vy, vz, wx, wy, wz = s[j, 0], s[j, 1], s[j, 2], s[j, 3], s[j, 4], s[j, 5]
        mx, my, mz = cc[j, 0], cc[j, 1], cc[j, 2]
        f[0] = cm[j] * vx + (wy * mz - wz * my)
        f[1] = cm[j] * vy + (wz * mx - wx * mz)
        f[2] = cm[j] * vz + (wx * my - wy * mx)
        f[3] = (my * vz - mz * vy) + ci[j, 0, 0] * wx + ci[j, 0, 1] * wy + ci[j, 0, 2] * wz
        f[4] = (mz * vx - mx * vz) + ci[j, 1, 0] * wx + ci[j, 1, 1] * wy + ci[j, 1, 2] * wz
        f[5] = (mx * vy - my * vx) + ci[j, 2, 0] * wx + ci[j, 2, 1] * wy + ci[j, 2, 2] * wz
        i = j
        while i >= 0:
            acc = 0.0
            for a in range(6):
                acc += s[i, a] * f[a]
            m[i, j] = acc
            m[j, i] = acc
            i = parent[i]
