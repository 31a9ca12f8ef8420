"""The sponge's foam law and its contact layer, compiled (between ``mj_step1`` and ``mj_step2``).

Oracle: :mod:`vicbench.robot.foam` (``FoamLaw.force``/``next_branch`` and ``FoamContact.apply``): the same
expressions in the same order, so the force, the hysteresis state and the layer's generalised force agree
bit for bit (``tests/test_foam.py``). The law's constants are one flat array (``FP_*``, filled by
:meth:`vicbench.robot.foam.FoamContact.kernel_args`), its running state another (``FS_*``, the very array
behind ``FoamContact.compression``/``compression_rate``/``force``/``branch``).
"""

from __future__ import annotations

import math

import numpy as np

from vicbench.kernels import mujoco_api as api
from vicbench.kernels.jit import kernel

# constants (FoamLaw, FoamContact)
FP_H = 0  # free thickness, m
FP_A = 1  # area * plateau stress, N
FP_E_RATIO = 2  # E / sigma_p
FP_EPS_D = 3  # densification strain
FP_CAP_D = 4  # compression beyond which the loading curve is linear, m
FP_CAP_F = 5  # force there, N
FP_CAP_SLOPE = 6  # slope beyond it, N/m
FP_VISCOUS = 7  # Hunt-Crossley c, s/m
FP_HYSTERESIS = 8  # beta
FP_DELTA = 9  # hysteresis travel, m
FP_LAYER_K = 10  # the layer's rest spring out of contact, N/m
FP_LAYER_D = 11  # and its damper, N s/m
FP_FACE_SITE = 12  # site at the undeformed contact face
FP_SURFACE_SITE = 13  # site on the table surface
FP_LAYER_QADR = 14  # the layer joint's qpos address
FP_LAYER_DADR = 15  # and its dof address
FP_SIZE = 16

# running state
FS_COMPRESSION = 0
FS_RATE = 1
FS_FORCE = 2
FS_BRANCH = 3
FS_SIZE = 4


@kernel
def elastic(par: np.ndarray, d: float) -> float:
    """Loading branch ``F_e(d)``, N (0 for ``d <= 0``)."""
    if d <= 0.0:
        return 0.0
    if d >= par[FP_CAP_D]:
        return par[FP_CAP_F] + par[FP_CAP_SLOPE] * (d - par[FP_CAP_D])
    eps = d / par[FP_H]
    r = eps / par[FP_EPS_D]
    return par[FP_A] * (1.0 - math.exp(-par[FP_E_RATIO] * eps) + r * r / (1.0 - r))


@kernel
def force(par: np.ndarray, d: float, d_rate: float, branch: float) -> float:
    """Normal force ``F(d, d', z)`` through the foam, N (``>= 0``)."""
    if d <= 0.0:
        return 0.0
    f = elastic(par, d) * (1.0 + par[FP_VISCOUS] * d_rate) * (1.0 - 0.5 * par[FP_HYSTERESIS] * (1.0 - branch))
    return f if f > 0.0 else 0.0


@kernel
def next_branch(par: np.ndarray, branch: float, step: float) -> float:
    """The hysteresis state after the compression changes by ``step`` m."""
    if step > 0.0:
        return 1.0 - (1.0 - branch) * math.exp(-step / par[FP_DELTA])
    if step < 0.0:
        return -1.0 + (1.0 + branch) * math.exp(step / par[FP_DELTA])
    return branch


@kernel
def apply_foam(
    model: int,
    data: int,
    site_xpos: np.ndarray,
    qpos: np.ndarray,
    qvel: np.ndarray,
    qfrc_applied: np.ndarray,
    par: np.ndarray,
    state: np.ndarray,
    buf: np.ndarray,
) -> float:
    """The law at the current state (kinematics from ``mj_step1``), written into the layer joint; the force."""
    face = int(par[FP_FACE_SITE])
    surface = int(par[FP_SURFACE_SITE])
    layer_v = int(par[FP_LAYER_DADR])
    api.mj_object_velocity(model, data, api.OBJ_SITE, surface, buf, 0)
    surface_vz = buf[5]
    api.mj_object_velocity(model, data, api.OBJ_SITE, face, buf, 0)
    depth = site_xpos[surface, 2] - site_xpos[face, 2]
    rate = surface_vz - buf[5]
    if depth > 0.0:
        z = next_branch(par, state[FS_BRANCH], depth - state[FS_COMPRESSION]) if state[FS_COMPRESSION] > 0.0 else 1.0
        f = force(par, depth, rate, z)
        qfrc_applied[layer_v] = f
        state[FS_BRANCH] = z
    else:
        f = 0.0
        qfrc_applied[layer_v] = -par[FP_LAYER_K] * qpos[int(par[FP_LAYER_QADR])] - par[FP_LAYER_D] * qvel[layer_v]
    state[FS_COMPRESSION] = depth
    state[FS_RATE] = rate
    state[FS_FORCE] = f
    return f
