"""The table-cleaning environment's per-tick bookkeeping around the physics step, compiled.

One environment tick is ``control`` (tank update with the state the policy
observed, then the impedance tick, commands written into MuJoCo), the
physics step (:mod:`vicbench.kernels.plant`) and the model terms at the new
state (:mod:`vicbench.kernels.rigid_body`), then ``observe`` (contact force,
momentum observer, TCP state after the step, the record row, the reward sums
and the safety check). :func:`run_ticks` runs a decision's undisturbed ticks
in one call; a tick where a disturbance acts runs :func:`control_step`, the
model terms and :func:`observe` from Python (the same bits). The environment's running state is one
flat array (``E_*``), its constants another (``EP_*``); the episode record is
a float matrix (``R_*`` columns) and an integer matrix (``RI_*`` columns),
preallocated for the whole episode. ``tests/test_env_kernel.py`` holds an
environment's ticks against the NumPy controller and observer (tick by tick)
and its tank against :class:`~vicbench.optimize.EnergyTank` (bit for bit).
"""

from __future__ import annotations

import numpy as np

from vicbench.kernels import impedance as imp
from vicbench.kernels import mujoco_api as api
from vicbench.kernels.foam import FS_EDGE, FS_FORCE
from vicbench.kernels.jit import kernel
from vicbench.kernels.observer import S_WRENCH, observer_update
from vicbench.kernels.packed import f64_1, f64_2, f64_3, i64_1, i64_2
from vicbench.kernels.plant import physics_step
from vicbench.kernels.rigid_body import rigid_body_terms
from vicbench.kernels.scratch import empty1
from vicbench.kernels.tank import tank_advance

# running state
E_POS = 0  # TCP position at the start of the next tick
E_VEL = 3  # TCP velocity at the start of the next tick
E_FORCE_EST = 6  # F_ext_hat after the last tick
E_K = 9  # stiffness applied at the last tick
E_TANK = 12  # tank energy
E_HUMAN = 13  # human force on the end-effector during this tick
E_TICKS = 16  # reward sums of the current decision: ticks, force term, position term, saturated
E_FORCE_SQ = 17
E_POS_SQ = 18
E_SATURATED = 19
E_DAMPING = 20  # translational damping matrix the controller applied at the last tick (3 x 3, row-major)
E_D_PREV = 29  # damping matrix of the tank's dissipation term for this decision (3 x 3, row-major)
E_SIZE = 38

# constants
EP_DT = 0
EP_FORCE_SCALE = 1
EP_POSITION_SCALE = 2
EP_F_MAX = 3
EP_SAFETY_TRUE = 6  # 1: the safety monitor reads the true contact force, 0: the estimate
EP_K_MIN = 7
EP_EPS = 10
EP_T_MAX = 11
EP_GAIN = 12  # observer gain
EP_SIZE = 13

# record columns (floats)
R_T = 0
R_POS = 1
R_VEL = 4
R_REF_POS = 7
R_REF_VEL = 10
R_REF_FORCE = 13
R_FORCE_TRUE = 16
R_FORCE_EST = 19
R_STIFFNESS = 22
R_TANK = 25
R_HUMAN = 26
R_TABLE_LIFT = 29
R_FOAM_FORCE = 30  # the plant's foam law
R_SIZE = 31

# record columns (integers)
RI_PHASE = 0
RI_IN_CONTACT = 1
RI_DISTURBANCE = 2
RI_SATURATED = 3
RI_PAD_LIMIT = 4  # the plant's layer limits
RI_SIZE = 5

RECORD_COLUMNS: dict[str, tuple[str, int, int]] = {
    "t": ("f", R_T, 0),
    "pos": ("f", R_POS, 3),
    "vel": ("f", R_VEL, 3),
    "ref_pos": ("f", R_REF_POS, 3),
    "ref_vel": ("f", R_REF_VEL, 3),
    "ref_force": ("f", R_REF_FORCE, 3),
    "force_true": ("f", R_FORCE_TRUE, 3),
    "force_est": ("f", R_FORCE_EST, 3),
    "stiffness": ("f", R_STIFFNESS, 3),
    "tank_energy": ("f", R_TANK, 0),
    "human_force": ("f", R_HUMAN, 3),
    "table_lift": ("f", R_TABLE_LIFT, 0),
    "phase": ("i", RI_PHASE, 0),
    "in_contact": ("i", RI_IN_CONTACT, 0),
    "disturbance": ("i", RI_DISTURBANCE, 0),
    "torque_saturated": ("i", RI_SATURATED, 0),
    "foam_force": ("f", R_FOAM_FORCE, 0),
    "pad_limit": ("i", RI_PAD_LIMIT, 0),
}
"""Where each field of :data:`vicbench.episode_record.RECORD_FIELDS` lives: float (``f``) or integer (``i``)
matrix, first column, width (0: a scalar per tick). A test keeps it in sync with the declaration."""


@kernel
def control(
    m: np.ndarray,
    nle: np.ndarray,
    g: np.ndarray,
    j_world: np.ndarray,
    rot_joint: np.ndarray,
    pos_joint: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    ref: np.ndarray,
    rot_d: np.ndarray,
    par: np.ndarray,
    gains: np.ndarray,
    base_vel: np.ndarray,
    out: np.ndarray,
    ctrl: np.ndarray,
    act: np.ndarray,
    st: np.ndarray,
    ep: np.ndarray,
    k: np.ndarray,
    j: int,
) -> int:
    """Tank step with the observed state (e, xd before the tick), then the impedance tick toward ``ref[j, 0:3]``.

    The arguments that change every tick come last (the environment passes the others as one tuple).
    """
    x_d = ref[j, 0:3]
    e = st[E_POS : E_POS + 3] - x_d
    st[E_TANK] = tank_advance(
        st[E_TANK],
        k,
        e,
        st[E_VEL : E_VEL + 3],
        st[E_D_PREV : E_D_PREV + 9],
        ep[EP_K_MIN : EP_K_MIN + 3],
        ep[EP_EPS],
        ep[EP_T_MAX],
        True,
        ep[EP_DT],
    )
    for c in range(3):
        st[E_K + c] = k[c]
    return imp.impedance_tick(
        m, nle, g, j_world, rot_joint, pos_joint, q, qd, x_d, rot_d, k, par, gains, base_vel, out, ctrl, act
    )


@kernel
def control_step(
    m: np.ndarray,
    nle: np.ndarray,
    g: np.ndarray,
    j_world: np.ndarray,
    rot_joint: np.ndarray,
    pos_joint: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    ref: np.ndarray,
    rot_d: np.ndarray,
    par: np.ndarray,
    gains: np.ndarray,
    base_vel: np.ndarray,
    out: np.ndarray,
    ctrl: np.ndarray,
    act: np.ndarray,
    st: np.ndarray,
    ep: np.ndarray,
    model: int,
    data: int,
    site_xpos: np.ndarray,
    qpos: np.ndarray,
    qvel: np.ndarray,
    qfrc_applied: np.ndarray,
    pair_friction: np.ndarray,
    foam_par: np.ndarray,
    foam_state: np.ndarray,
    plant_par: np.ndarray,
    plant_state: np.ndarray,
    buf: np.ndarray,
    k: np.ndarray,
    j: int,
) -> int:
    """:func:`control`, then (if it succeeded) the plant's physics step (:func:`vicbench.kernels.plant.physics_step`,
    arguments ``model`` .. ``buf``); returns the control status."""
    status = control(
        m, nle, g, j_world, rot_joint, pos_joint, q, qd, ref, rot_d, par, gains, base_vel, out, ctrl, act, st, ep, k, j
    )
    if status == 0:
        physics_step(
            model, data, site_xpos, qpos, qvel, qfrc_applied, pair_friction, foam_par, foam_state, plant_par,
            plant_state, buf,
        )  # fmt: skip
    return status


@kernel
def observe(
    m: np.ndarray,
    g: np.ndarray,
    ct_qd: np.ndarray,
    j_world: np.ndarray,
    rot_joint: np.ndarray,
    pos_joint: np.ndarray,
    frame: np.ndarray,
    qd: np.ndarray,
    out: np.ndarray,
    obs_state: np.ndarray,
    tcp: np.ndarray,
    st: np.ndarray,
    ep: np.ndarray,
    ref: np.ndarray,
    rec: np.ndarray,
    rec_i: np.ndarray,
    phases: np.ndarray,
    noise: np.ndarray,
    j: int,
    i: int,
    efc_force: np.ndarray,
    efc_address: np.ndarray,
    contact_frame: np.ndarray,
    n_contacts: int,
    f_true: np.ndarray,
    foam_state: np.ndarray,
    pad_limit: bool,
    active: int,
    table_lift: float,
) -> int:
    """After the physics step of tick ``i`` (reference row and phase ``j``): the contact force, observer,
    record row ``i``, reward sums, safety.

    ``noise`` (7,): the torque sensors' error added to the applied arm torque. ``efc_force``,
    ``efc_address``, ``contact_frame``, ``n_contacts``: MuJoCo's contacts after the step
    (:func:`contact_force` sums them into ``f_true``); ``foam_state``: the plant's foam law state
    (``kernels.foam.FS_*``); ``pad_limit``: whether a limit of the pad's layer carried force or an edge of the pad
    bottomed out. Returns -1, or
    the axis (0, 1, 2) on which the safety signal exceeded F_max (the largest excess).
    """
    contact_force(efc_force, efc_address, contact_frame, n_contacts, f_true)
    return observe_core(
        m, g, ct_qd, j_world, rot_joint, pos_joint, frame, qd, out, obs_state, tcp, st, ep, ref, rec, rec_i,
        phases, noise, j, i, f_true, n_contacts > 0, foam_state, pad_limit, active, table_lift,
    )  # fmt: skip


@kernel
def observe_core(
    m: np.ndarray,
    g: np.ndarray,
    ct_qd: np.ndarray,
    j_world: np.ndarray,
    rot_joint: np.ndarray,
    pos_joint: np.ndarray,
    frame: np.ndarray,
    qd: np.ndarray,
    out: np.ndarray,
    obs_state: np.ndarray,
    tcp: np.ndarray,
    st: np.ndarray,
    ep: np.ndarray,
    ref: np.ndarray,
    rec: np.ndarray,
    rec_i: np.ndarray,
    phases: np.ndarray,
    noise: np.ndarray,
    j: int,
    i: int,
    f_true: np.ndarray,
    in_contact: bool,
    foam_state: np.ndarray,
    pad_limit: bool,
    active: int,
    table_lift: float,
) -> int:
    """:func:`observe` with the contact force ``f_true`` summed already (``in_contact``: any contact)."""
    dt = ep[EP_DT]
    phase = phases[j]
    tau = empty1(7)
    for c in range(7):
        tau[c] = out[imp.O_ARM + c] + noise[c]
    if not observer_update(m, g, ct_qd, j_world, rot_joint, pos_joint, frame, qd, tau, ep[EP_GAIN], dt, obs_state, tcp):
        return -2
    row = rec[i]
    row[R_T] = i * dt
    pos_sq = 0.0
    for c in range(3):
        x_d = ref[j, c]
        before = st[E_POS + c]
        row[R_POS + c] = before
        row[R_VEL + c] = st[E_VEL + c]
        row[R_REF_POS + c] = x_d
        row[R_REF_VEL + c] = ref[j, 3 + c]
        row[R_REF_FORCE + c] = ref[j, 6 + c]
        row[R_FORCE_TRUE + c] = f_true[c]
        f_est = obs_state[S_WRENCH + c]
        row[R_FORCE_EST + c] = f_est
        row[R_STIFFNESS + c] = st[E_K + c]
        row[R_HUMAN + c] = st[E_HUMAN + c]
        err = before - x_d
        pos_sq += err * err
        st[E_FORCE_EST + c] = f_est
        st[E_POS + c] = tcp[c]
        st[E_VEL + c] = tcp[3 + c]
    for c in range(9):
        st[E_DAMPING + c] = out[imp.O_DAMPING_T + c]
    row[R_TANK] = st[E_TANK]
    row[R_TABLE_LIFT] = table_lift
    row[R_FOAM_FORCE] = foam_state[FS_FORCE]
    saturated = out[imp.O_ANY_SATURATED] != 0.0
    irow = rec_i[i]
    irow[RI_PHASE] = phase
    irow[RI_IN_CONTACT] = 1 if in_contact else 0
    irow[RI_DISTURBANCE] = active
    irow[RI_SATURATED] = 1 if saturated else 0
    irow[RI_PAD_LIMIT] = 1 if pad_limit else 0

    st[E_TICKS] += 1.0
    if phase % 2 == 0:  # contact phase (stroke)
        fs = (f_true[2] - ref[j, 8]) / ep[EP_FORCE_SCALE]
        st[E_FORCE_SQ] += fs * fs
    scale = ep[EP_POSITION_SCALE]
    st[E_POS_SQ] += pos_sq / (scale * scale)  # not ** 2: CPython's pow rounds otherwise (the interpreted tier)
    if saturated:
        st[E_SATURATED] = 1.0

    axis = -1
    worst = 0.0
    for c in range(3):
        sig = f_true[c] if ep[EP_SAFETY_TRUE] != 0.0 else obs_state[S_WRENCH + c]
        over = abs(sig) - ep[EP_F_MAX + c]
        if abs(sig) > ep[EP_F_MAX + c] and (axis < 0 or over > worst):
            axis = c
            worst = over
    return axis


# observation buffer (one fresh array per step; the observation's values are views of it)
OBS_LAYOUT = (
    ("pos", 0, 3),
    ("vel", 3, 3),
    ("pos_error", 6, 3),
    ("force_est", 9, 3),
    ("ref_pos", 12, 3),
    ("ref_vel", 15, 3),
    ("ref_force", 18, 3),
    ("ref_force_std", 21, 3),
    ("stiffness_prev", 24, 3),
    ("damping_prev", 27, 3),
    ("tank_energy", 30, 1),
    ("time", 31, 1),
    ("phase", 32, 1),
    ("damping_force_prev", 33, 3),
)
OBS_SIZE = 36


@kernel
def observation(st: np.ndarray, ref: np.ndarray, std: np.ndarray, j: int, time: float, phase: float) -> np.ndarray:
    """A new observation buffer (layout :data:`OBS_LAYOUT`) for the tick that reference row ``j`` describes."""
    buf = np.empty(OBS_SIZE)
    fill_observation(st, ref, std, j, time, phase, buf)
    return buf


@kernel
def fill_observation(
    st: np.ndarray, ref: np.ndarray, std: np.ndarray, j: int, time: float, phase: float, buf: np.ndarray
) -> None:
    """:func:`observation` into ``buf`` (:data:`OBS_SIZE`,)."""
    for c in range(3):
        pos = st[E_POS + c]
        buf[c] = pos
        buf[3 + c] = st[E_VEL + c]
        buf[6 + c] = pos - ref[j, c]
        buf[9 + c] = st[E_FORCE_EST + c]
        buf[12 + c] = ref[j, c]
        buf[15 + c] = ref[j, 3 + c]
        buf[18 + c] = ref[j, 6 + c]
        buf[21 + c] = std[j, c]
        buf[24 + c] = st[E_K + c]
        buf[27 + c] = st[E_DAMPING + 4 * c]  # the diagonal
        row = E_DAMPING + 3 * c
        buf[33 + c] = st[row] * st[E_VEL] + st[row + 1] * st[E_VEL + 1] + st[row + 2] * st[E_VEL + 2]
    buf[30] = st[E_TANK]
    buf[31] = time
    buf[32] = phase


@kernel
def clip_action(a: np.ndarray, k_min: np.ndarray, k_max: np.ndarray, k: np.ndarray) -> int:
    """``k = clip(a, k_min, k_max)``; returns -1 if ``a`` has NaN/inf, 1 if it was clipped, else 0."""
    clipped = 0
    for c in range(3):
        v = a[c]
        if not np.isfinite(v):
            return -1
        w = min(max(v, k_min[c]), k_max[c])
        if w != v:
            clipped = 1
        k[c] = w
    return clipped


@kernel
def begin_decision(st: np.ndarray, applied_damping: bool, two_zeta: float) -> None:
    """Start a decision: zero its reward sums; the tank's damping is the applied one or eq. (16)'s 2 zeta sqrt(k)."""
    for c in range(E_TICKS, E_SATURATED + 1):
        st[c] = 0.0
    for c in range(9):
        st[E_D_PREV + c] = st[E_DAMPING + c] if applied_damping else 0.0
    if not applied_damping:
        for c in range(3):
            st[E_D_PREV + 4 * c] = two_zeta * np.sqrt(st[E_K + c])


@kernel
def contact_force(efc_force: np.ndarray, efc_address: np.ndarray, frame: np.ndarray, n: int, out: np.ndarray) -> None:
    """``out`` = the total force (3,) the table exerts on the sponge from MuJoCo's ``n`` contacts, world frame.

    Contact ``i``'s force in its frame is ``efc_force[efc_address[i] : +3]`` (elliptic cones: normal, two
    tangents), its frame's rows ``frame[i]`` (9,); the force on the end-effector is minus their sum. A contact
    MuJoCo excluded from the constraints (``efc_address`` -1: beyond its margin) carries none. The sum runs in
    the order of :meth:`vicbench.robot.plant.MocaPlant.contact_force` (NumPy, its oracle), bit for bit.
    """
    for c in range(3):
        acc = 0.0
        first = True
        for i in range(n):
            a = efc_address[i]
            if a < 0:
                continue
            for j in range(3):
                v = efc_force[a + j] * frame[i, 3 * j + c]
                acc = v if first else acc + v
                first = False
        out[c] = 0.0 if first else -acc


@kernel
def start_decision(
    a: np.ndarray,
    k_min: np.ndarray,
    k_max: np.ndarray,
    k: np.ndarray,
    st: np.ndarray,
    applied_damping: bool,
    two_zeta: float,
) -> int:
    """:func:`clip_action` then, unless ``a`` has NaN/inf (-1), :func:`begin_decision`; returns clip's code."""
    code = clip_action(a, k_min, k_max, k)
    if code >= 0:
        begin_decision(st, applied_damping, two_zeta)
    return code


@kernel
def contact_force_in_data(data: int, layout: np.ndarray, out: np.ndarray) -> int:
    """:func:`contact_force` reading the contacts and constraint forces straight from the ``mjData`` at
    ``data`` (offsets ``layout``, :data:`vicbench.kernels.mujoco_api.DATA_LAYOUT`); returns ``ncon``. The same
    sum in the same order, so the same bits."""
    n = api.load_i32(data + layout[api.DL_NCON])
    contacts = api.load_i64(data + layout[api.DL_CONTACT])
    efc_force = api.load_i64(data + layout[api.DL_EFC_FORCE])
    size = layout[api.DL_CONTACT_SIZE]
    frame = layout[api.DL_CONTACT_FRAME]
    address = layout[api.DL_CONTACT_EFC_ADDRESS]
    for c in range(3):
        acc = 0.0
        first = True
        for i in range(n):
            contact = contacts + i * size
            a = api.load_i32(contact + address)
            if a < 0:  # excluded from the constraints: no force
                continue
            for j in range(3):
                v = api.load_f64(efc_force + 8 * (a + j)) * api.load_f64(contact + frame + 8 * (3 * j + c))
                acc = v if first else acc + v
                first = False
        out[c] = 0.0 if first else -acc
    return n


@kernel
def pad_limit_in_data(data: int, layout: np.ndarray, pad_joints: np.ndarray, limit_type: int) -> bool:
    """Whether a joint-limit constraint of one of ``pad_joints`` carries force in the ``mjData`` at ``data``
    (:meth:`vicbench.robot.plant.MocaPlant.pad_limit`, read from the struct)."""
    if api.load_i32(data + layout[api.DL_NL]) == 0:
        return False
    n = api.load_i32(data + layout[api.DL_NEFC])
    types = api.load_i64(data + layout[api.DL_EFC_TYPE])
    ids = api.load_i64(data + layout[api.DL_EFC_ID])
    forces = api.load_i64(data + layout[api.DL_EFC_FORCE])
    for r in range(n):
        if api.load_i32(types + 4 * r) != limit_type:
            continue
        jid = api.load_i32(ids + 4 * r)
        for p in range(pad_joints.size):
            if pad_joints[p] == jid and api.load_f64(forces + 8 * r) != 0.0:
                return True
    return False


# run_ticks results
RT_TICKS = 0  # ticks run
RT_SATURATED = 1  # ticks with a saturated arm torque
RT_STATUS = 2  # the controller's failure status (0: none)
RT_AXIS = 3  # -1, the axis of a safety signal above F_max (0..2, the last tick's), or -2: observer failure
RT_CLIP = 4  # with an action: clip's code (:func:`clip_action`: -1 NaN/inf, no tick ran; 1 clipped; 0)
RT_SIZE = 5


@kernel
def run_ticks(
    m: np.ndarray,
    nle: np.ndarray,
    g: np.ndarray,
    j_world: np.ndarray,
    rot_joint: np.ndarray,
    pos_joint: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    ref: np.ndarray,
    rot_d: np.ndarray,
    par: np.ndarray,
    gains: np.ndarray,
    base_vel: np.ndarray,
    out: np.ndarray,
    ctrl: np.ndarray,
    act: np.ndarray,
    st: np.ndarray,
    ep: np.ndarray,
    model: int,
    data: int,
    site_xpos: np.ndarray,
    qpos: np.ndarray,
    qvel: np.ndarray,
    qfrc_applied: np.ndarray,
    pair_friction: np.ndarray,
    foam_par: np.ndarray,
    foam_state: np.ndarray,
    plant_par: np.ndarray,
    plant_state: np.ndarray,
    buf: np.ndarray,
    jtype: np.ndarray,
    axis: np.ndarray,
    parent: np.ndarray,
    place_rot: np.ndarray,
    place_pos: np.ndarray,
    mass: np.ndarray,
    lever: np.ndarray,
    inertia: np.ndarray,
    gravity: np.ndarray,
    joint_rots: np.ndarray,
    joint_trans: np.ndarray,
    ct_qd: np.ndarray,
    frame: np.ndarray,
    obs_state: np.ndarray,
    tcp: np.ndarray,
    rec: np.ndarray,
    rec_i: np.ndarray,
    phases: np.ndarray,
    layout: np.ndarray,
    pad_joints: np.ndarray,
    limit_type: int,
    table_site: int,
    table_height: float,
    table_offset: float,
    f_true: np.ndarray,
    safety_stop: bool,
    noise: np.ndarray,
    noise_row: int,
    k: np.ndarray,
    i0: int,
    n: int,
    n_ref: int,
    max_ticks: int,
    result: np.ndarray,
    a: np.ndarray,
    k_min: np.ndarray,
    k_max: np.ndarray,
    applied_damping: bool,
    two_zeta: float,
    ref_std: np.ndarray,
    phases_f: np.ndarray,
    dt: float,
    obs: np.ndarray,
) -> None:
    """Up to ``n`` undisturbed ticks from tick ``i0`` in one call, each exactly the environment's tick: the tank,
    the controller and the physics step (:func:`control_step`), the
    model terms at the state reached (:func:`vicbench.kernels.rigid_body.rigid_body_terms` into the arrays
    ``m`` .. ``ct_qd`` the kernels read), the contact force and the pad's limits read from the ``mjData``,
    then :func:`observe_core` (no disturbance acts: the caller runs the ticks where one does itself).

    ``noise``: the sensor noise chunk, row ``noise_row`` for the first tick (-1: no noise). Stops after a
    controller failure, an observer failure, a safety stop (``safety_stop``) or tick ``max_ticks``; ``result``
    (``RT_*``) says how many ticks ran and why it stopped.

    A whole decision in one call (the environment's step when all its ticks are undisturbed): with an action
    ``a`` (3,), first :func:`start_decision` (clip ``a`` into ``k`` between ``k_min`` and ``k_max``, start the
    reward sums and the tank's damping; NaN/inf: no tick runs), and with ``obs`` of :data:`OBS_SIZE` the
    observation after the last tick run (:func:`fill_observation`; ``ref_std``, the phases as floats, ``dt``).
    Empty ``a`` / ``obs``: neither.
    """
    zero = empty1(7)  # the sensor noise of a noiseless tick
    for c in range(7):
        zero[c] = 0.0
    result[RT_TICKS] = 0
    result[RT_SATURATED] = 0
    result[RT_STATUS] = 0
    result[RT_AXIS] = -1
    result[RT_CLIP] = 0
    if a.shape[0] == 3:
        code = start_decision(a, k_min, k_max, k, st, applied_damping, two_zeta)
        result[RT_CLIP] = code
        if code < 0:
            return
    for t in range(n):
        i = i0 + t
        j = i if i < n_ref else n_ref - 1
        status = control_step(
            m, nle, g, j_world, rot_joint, pos_joint, q, qd, ref, rot_d, par, gains, base_vel, out, ctrl, act, st,
            ep, model, data, site_xpos, qpos, qvel, qfrc_applied, pair_friction, foam_par, foam_state, plant_par,
            plant_state, buf, k, j,
        )  # fmt: skip
        if status != 0:
            result[RT_STATUS] = status
            return
        if out[imp.O_ANY_SATURATED] != 0.0:
            result[RT_SATURATED] += 1
        rigid_body_terms(
            jtype, axis, parent, place_rot, place_pos, mass, lever, inertia, gravity, q, qd, joint_rots,
            joint_trans, j_world, m, nle, g, ct_qd,
        )  # fmt: skip
        ncon = contact_force_in_data(data, layout, f_true)
        pad = foam_state[FS_EDGE] != 0.0 or pad_limit_in_data(data, layout, pad_joints, limit_type)
        table_lift = site_xpos[table_site, 2] - table_height - table_offset
        tick_noise = noise[noise_row + t] if noise_row >= 0 else zero
        code = observe_core(
            m, g, ct_qd, j_world, rot_joint, pos_joint, frame, qd, out, obs_state, tcp, st, ep, ref, rec, rec_i,
            phases, tick_noise, j, i, f_true, ncon > 0, foam_state, pad, -1, table_lift,
        )  # fmt: skip
        result[RT_TICKS] = t + 1
        if code == -2 or (code >= 0 and safety_stop):
            result[RT_AXIS] = code
            break
        if i + 1 >= max_ticks:
            break
    if obs.shape[0] == OBS_SIZE:
        i = i0 + result[RT_TICKS]
        j = i if i < n_ref else n_ref - 1
        fill_observation(st, ref, ref_std, j, i * dt, phases_f[j], obs)


RUN_TICKS_PACK: tuple[tuple[str, ...], ...] = (
    ("m", "f8", 2),
    ("nle", "f8", 1),
    ("g", "f8", 1),
    ("j_world", "f8", 2),
    ("rot_joint", "f8", 2),
    ("pos_joint", "f8", 1),
    ("q", "f8", 1),
    ("qd", "f8", 1),
    ("ref", "f8", 2, "readonly"),
    ("rot_d", "f8", 2),
    ("par", "f8", 1),
    ("gains", "f8", 1),
    ("base_vel", "f8", 1),
    ("out", "f8", 1),
    ("ctrl", "f8", 1),
    ("act", "i8", 1),
    ("st", "f8", 1),
    ("ep", "f8", 1),
    ("model", "int"),
    ("data", "int"),
    ("site_xpos", "f8", 2),
    ("qpos", "f8", 1),
    ("qvel", "f8", 1),
    ("qfrc_applied", "f8", 1),
    ("pair_friction", "f8", 2),
    ("foam_par", "f8", 1),
    ("foam_state", "f8", 1),
    ("plant_par", "f8", 1),
    ("plant_state", "f8", 1),
    ("buf", "f8", 1),
    ("jtype", "i8", 1),
    ("axis", "f8", 2),
    ("parent", "i8", 1),
    ("place_rot", "f8", 3),
    ("place_pos", "f8", 2),
    ("mass", "f8", 1),
    ("lever", "f8", 2),
    ("inertia", "f8", 3),
    ("gravity", "f8", 1),
    ("joint_rots", "f8", 3),
    ("joint_trans", "f8", 2),
    ("ct_qd", "f8", 1),
    ("frame", "f8", 1),
    ("obs_state", "f8", 1),
    ("tcp", "f8", 1),
    ("rec", "f8", 2),
    ("rec_i", "i8", 2),
    ("phases", "i8", 1, "readonly"),
    ("layout", "i8", 1),
    ("pad_joints", "i8", 1),
    ("limit_type", "int"),
    ("table_site", "int"),
    ("table_height", "float"),
    ("table_offset", "float"),
    ("f_true", "f8", 1),
    ("safety_stop", "bool"),
    ("n_ref", "int"),
    ("max_ticks", "int"),
    ("k_min", "f8", 1),
    ("k_max", "f8", 1),
    ("applied_damping", "bool"),
    ("two_zeta", "float"),
    ("ref_std", "f8", 2, "readonly"),
    ("phases_f", "f8", 1),
    ("dt", "float"),
)
"""The arguments of :func:`run_ticks` that stay the same for an episode, in its order, as
:func:`vicbench.kernels.packed.pack` packs them for :func:`run_packed` (a test holds it to the signature)."""


@kernel
def run_packed(
    addr: np.ndarray,
    shape: np.ndarray,
    ints: np.ndarray,
    floats: np.ndarray,
    noise: np.ndarray,
    noise_row: int,
    k: np.ndarray,
    i0: int,
    n: int,
    result: np.ndarray,
    a: np.ndarray,
    obs: np.ndarray,
) -> None:
    """:func:`run_ticks` with its episode-constant arguments packed (:data:`RUN_TICKS_PACK`, entry ``i`` at
    index ``i`` of ``addr`` / ``shape`` / ``ints`` / ``floats``): a call of 12 arguments instead of 73."""
    run_ticks(
        f64_2(addr[0], shape[0]),  # m
        f64_1(addr[1], shape[1]),  # nle
        f64_1(addr[2], shape[2]),  # g
        f64_2(addr[3], shape[3]),  # j_world
        f64_2(addr[4], shape[4]),  # rot_joint
        f64_1(addr[5], shape[5]),  # pos_joint
        f64_1(addr[6], shape[6]),  # q
        f64_1(addr[7], shape[7]),  # qd
        f64_2(addr[8], shape[8]),  # ref
        f64_2(addr[9], shape[9]),  # rot_d
        f64_1(addr[10], shape[10]),  # par
        f64_1(addr[11], shape[11]),  # gains
        f64_1(addr[12], shape[12]),  # base_vel
        f64_1(addr[13], shape[13]),  # out
        f64_1(addr[14], shape[14]),  # ctrl
        i64_1(addr[15], shape[15]),  # act
        f64_1(addr[16], shape[16]),  # st
        f64_1(addr[17], shape[17]),  # ep
        ints[18],  # model
        ints[19],  # data
        f64_2(addr[20], shape[20]),  # site_xpos
        f64_1(addr[21], shape[21]),  # qpos
        f64_1(addr[22], shape[22]),  # qvel
        f64_1(addr[23], shape[23]),  # qfrc_applied
        f64_2(addr[24], shape[24]),  # pair_friction
        f64_1(addr[25], shape[25]),  # foam_par
        f64_1(addr[26], shape[26]),  # foam_state
        f64_1(addr[27], shape[27]),  # plant_par
        f64_1(addr[28], shape[28]),  # plant_state
        f64_1(addr[29], shape[29]),  # buf
        i64_1(addr[30], shape[30]),  # jtype
        f64_2(addr[31], shape[31]),  # axis
        i64_1(addr[32], shape[32]),  # parent
        f64_3(addr[33], shape[33]),  # place_rot
        f64_2(addr[34], shape[34]),  # place_pos
        f64_1(addr[35], shape[35]),  # mass
        f64_2(addr[36], shape[36]),  # lever
        f64_3(addr[37], shape[37]),  # inertia
        f64_1(addr[38], shape[38]),  # gravity
        f64_3(addr[39], shape[39]),  # joint_rots
        f64_2(addr[40], shape[40]),  # joint_trans
        f64_1(addr[41], shape[41]),  # ct_qd
        f64_1(addr[42], shape[42]),  # frame
        f64_1(addr[43], shape[43]),  # obs_state
        f64_1(addr[44], shape[44]),  # tcp
        f64_2(addr[45], shape[45]),  # rec
        i64_2(addr[46], shape[46]),  # rec_i
        i64_1(addr[47], shape[47]),  # phases
        i64_1(addr[48], shape[48]),  # layout
        i64_1(addr[49], shape[49]),  # pad_joints
        ints[50],  # limit_type
        ints[51],  # table_site
        floats[52],  # table_height
        floats[53],  # table_offset
        f64_1(addr[54], shape[54]),  # f_true
        ints[55] != 0,  # safety_stop
        noise,
        noise_row,
        k,
        i0,
        n,
        ints[56],  # n_ref
        ints[57],  # max_ticks
        result,
        a,
        f64_1(addr[58], shape[58]),  # k_min
        f64_1(addr[59], shape[59]),  # k_max
        ints[60] != 0,  # applied_damping
        floats[61],  # two_zeta
        f64_2(addr[62], shape[62]),  # ref_std
        f64_1(addr[63], shape[63]),  # phases_f
        floats[64],  # dt
        obs,
    )
