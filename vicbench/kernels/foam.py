"""The sponge's foam law and its contact layer, compiled (between ``mj_step1`` and ``mj_step2``).

Oracle: :mod:`vicbench.robot.foam` (``FoamLaw.force``/``next_branch`` and ``FoamContact.apply``): the same
expressions in the same order, so the force, the hysteresis state, the edge flag and the generalised forces
on the layer's slide and tilt joints agree bit for bit (the law: ``tests/test_foam.py``; the plant step with
the face-conforming torque: ``tests/test_plant.py``). The law's constants are one flat array (``FP_*``, filled by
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
FP_CONFORM = 16  # 1: contact "face": the face-conforming torque (its gains may be 0), the weight preload, the edge flag
FP_LAYER_SITE = 17  # site at the centre of the layer's face
FP_LAYER_X_SITE = 18  # site along the layer's x from it
FP_LAYER_Y_SITE = 19  # site along the layer's y from it
FP_SKIN_BODY = 20  # the layer's body (its angular velocity)
FP_TILT_X_DADR = 21  # the layer's tilt joints' dof addresses
FP_TILT_Y_DADR = 22
FP_TILT_X_KP = 23  # the conforming torque's stiffness, N m/rad, and damping, N m s/rad, about each tilt axis
FP_TILT_X_KD = 24
FP_TILT_Y_KP = 25
FP_TILT_Y_KD = 26
FP_LAYER_WEIGHT = 27  # the layer's weight, N, held by its rest spring's preload out of contact
FP_LAYER_X_LENGTH = 28  # the distances of the x and y sites from the face's centre, m (fixed on the layer)
FP_LAYER_Y_LENGTH = 29
FP_CORNER_SITE = 30  # first of the four sites at the corners of the holder's undeformed face
FP_SIZE = 34

# running state
FS_COMPRESSION = 0
FS_RATE = 1
FS_FORCE = 2
FS_BRANCH = 3
FS_EDGE = 4  # 1: a corner of the holder's undeformed face lies below the table by the densification cap or more
FS_SIZE = 5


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
    """The law at the current state (kinematics from ``mj_step1``), written into the layer joint (and, contact
    ``"face"``, the face-conforming torque into the tilt joints and the edge flag into the state); the force."""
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
        rest = -par[FP_LAYER_K] * qpos[int(par[FP_LAYER_QADR])] - par[FP_LAYER_D] * qvel[layer_v]
        if par[FP_CONFORM] != 0.0:  # the layer's weight along its slide (+z, towards the table), held by the holder
            rest += par[FP_LAYER_WEIGHT] * layer_normal_z(site_xpos, par)
        qfrc_applied[layer_v] = rest
    if par[FP_CONFORM] != 0.0:
        conform_face(model, data, site_xpos, qfrc_applied, par, depth, buf)
        edge = 0.0
        for k in range(4):
            if site_xpos[surface, 2] - site_xpos[int(par[FP_CORNER_SITE + k]), 2] >= par[FP_CAP_D]:
                edge = 1.0
        state[FS_EDGE] = edge
    state[FS_COMPRESSION] = depth
    state[FS_RATE] = rate
    state[FS_FORCE] = f
    return f


@kernel
def match_table_velocity(
    model: int, data: int, site_xpos: np.ndarray, qvel: np.ndarray, par: np.ndarray, buf: np.ndarray
) -> bool:
    """The plastic touch-down (contact ``"face"``): on the step the layer first touches the table, its face's
    normal velocity becomes the table's, through the layer's slide (the law's face is massless: it comes to rest
    on the surface, the holder moving on). Nothing when face and table do not approach, or when the layer's
    normal is tipped 60 deg or more from the table's (its slide would then move the face mostly sideways).
    Returns whether ``qvel`` changed (then the caller redoes MuJoCo's velocity stage)."""
    api.mj_object_velocity(model, data, api.OBJ_SITE, int(par[FP_SURFACE_SITE]), buf, 0)
    surface_vz = buf[5]
    api.mj_object_velocity(model, data, api.OBJ_SITE, int(par[FP_LAYER_SITE]), buf, 0)
    closing = surface_vz - buf[5]
    nz = layer_normal_z(site_xpos, par)
    if closing <= 0.0 or nz > -0.5:
        return False
    v = int(par[FP_LAYER_DADR])
    qvel[v] = qvel[v] + closing / nz
    return True


@kernel
def layer_axes(site_xpos: np.ndarray, par: np.ndarray) -> tuple[float, float, float, float, float, float]:
    """The layer's x and y directions in the world, unnormalised: its x and y sites minus its face's centre."""
    c = int(par[FP_LAYER_SITE])
    i = int(par[FP_LAYER_X_SITE])
    j = int(par[FP_LAYER_Y_SITE])
    return (
        site_xpos[i, 0] - site_xpos[c, 0],
        site_xpos[i, 1] - site_xpos[c, 1],
        site_xpos[i, 2] - site_xpos[c, 2],
        site_xpos[j, 0] - site_xpos[c, 0],
        site_xpos[j, 1] - site_xpos[c, 1],
        site_xpos[j, 2] - site_xpos[c, 2],
    )


@kernel
def layer_normal_z(site_xpos: np.ndarray, par: np.ndarray) -> float:
    """World z of the layer's normal (its +z, towards the table: about -1 while the tool points down)."""
    x0, x1, _, y0, y1, _ = layer_axes(site_xpos, par)
    return (x0 * y1 - x1 * y0) / (par[FP_LAYER_X_LENGTH] * par[FP_LAYER_Y_LENGTH])


@kernel
def conform_face(
    model: int,
    data: int,
    site_xpos: np.ndarray,
    qfrc_applied: np.ndarray,
    par: np.ndarray,
    depth: float,
    buf: np.ndarray,
) -> None:
    """The torque on the layer's tilt joints that holds its face flat on the table while it touches, else 0.

    The error is the rotation taking the layer's normal (its +z, towards the table) onto the table's (world -z;
    the table only translates), ``n x (0, 0, -1)``, projected on the layer's x and y (the tilt axes, to first
    order in the tilts); the damping acts on the layer's angular velocity about them.
    """
    tx = int(par[FP_TILT_X_DADR])
    ty = int(par[FP_TILT_Y_DADR])
    if depth <= 0.0:
        qfrc_applied[tx] = 0.0
        qfrc_applied[ty] = 0.0
        return
    x0, x1, x2, y0, y1, y2 = layer_axes(site_xpos, par)
    lx = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
    ly = math.sqrt(y0 * y0 + y1 * y1 + y2 * y2)
    x0, x1, x2 = x0 / lx, x1 / lx, x2 / lx
    y0, y1, y2 = y0 / ly, y1 / ly, y2 / ly
    n0 = x1 * y2 - x2 * y1
    n1 = x2 * y0 - x0 * y2
    api.mj_object_velocity(model, data, api.OBJ_BODY, int(par[FP_SKIN_BODY]), buf, 0)
    ex = -x0 * n1 + x1 * n0
    ey = -y0 * n1 + y1 * n0
    wx = x0 * buf[0] + x1 * buf[1] + x2 * buf[2]
    wy = y0 * buf[0] + y1 * buf[1] + y2 * buf[2]
    qfrc_applied[tx] = par[FP_TILT_X_KP] * ex - par[FP_TILT_X_KD] * wx
    qfrc_applied[ty] = par[FP_TILT_Y_KP] * ey - par[FP_TILT_Y_KD] * wy
