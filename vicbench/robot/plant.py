"""The simulated MOCA plant: MuJoCo readouts and actuation, nothing else.

:class:`MocaPlant` owns the ``MjModel``/``MjData`` pair and exposes what a
real MOCA would: joint positions and velocities, arm torque and base velocity
commands. It also exposes what only a simulator knows (the true contact force
on the sponge, the table height) for metrics and tests, and the physical
disturbance inputs (table lift target, an external force on the end-effector).
It holds no control logic.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from vicbench.kernels import mujoco_api
from vicbench.kernels.interpreted import register_mujoco
from vicbench.kernels.tiers import kernels
from vicbench.robot.description import ARM_JOINTS, BASE_JOINTS, SKIN_LINK
from vicbench.robot.foam import FoamContact, FoamLaw
from vicbench.robot.mujoco_model import (
    FACE_CORNER_SITES,
    LAYER_SITES,
    PAD_LIMIT_JOINTS,
    SPONGE_COMPRESS_JOINT,
    SPONGE_PAIR,
    TABLE_GEOM,
    TCP_SITE,
    build_moca_model,
)
from vicbench.robot.scene_params import SceneParams

pk = kernels("plant")


def _as_slice(ids: list[int]) -> slice | np.ndarray:
    """Contiguous ids as a slice (cheaper to index with at 1 kHz), else an index array."""
    if ids == list(range(ids[0], ids[0] + len(ids))):
        return slice(ids[0], ids[0] + len(ids))
    return np.array(ids)


class MocaPlant:
    """MuJoCo simulation of MOCA at the table, stepped one physics step at a time."""

    def __init__(self, params: SceneParams | None = None) -> None:
        self.params = params or SceneParams()
        self.model = build_moca_model(self.params)
        self.data = mujoco.MjData(self.model)
        m = self.model
        joints = (*BASE_JOINTS, *ARM_JOINTS)
        self._qadr = np.array([m.jnt_qposadr[m.joint(j).id] for j in joints])
        self._dadr = np.array([m.jnt_dofadr[m.joint(j).id] for j in joints])
        if not (np.array_equal(self._qadr, np.arange(10)) and np.array_equal(self._dadr, np.arange(10))):
            raise RuntimeError("unexpected joint layout: robot DoFs must come first")  # pragma: no cover
        self._arm_act = _as_slice([m.actuator(f"{j}_motor").id for j in ARM_JOINTS])
        self._base_act = _as_slice([m.actuator(f"{j}_vel").id for j in BASE_JOINTS])
        self._table_act = m.actuator("table_lift_pos").id
        self._table_qadr = m.jnt_qposadr[m.joint("table_lift").id]
        self._table_dadr = m.jnt_dofadr[m.joint("table_lift").id]
        self._table = m.geom(TABLE_GEOM).id
        self._pair = m.pair(SPONGE_PAIR).id
        self._tcp_site = m.site(TCP_SITE).id
        self._tcp_body = m.site_bodyid[self._tcp_site]
        self._skin_body = m.body(SKIN_LINK).id
        self._table_surface = m.site("table_surface").id
        self._three = np.arange(3)
        self._pad_joints = np.array([m.joint(name).id for name in PAD_LIMIT_JOINTS])
        if m.opt.cone != mujoco.mjtCone.mjCONE_ELLIPTIC:  # pragma: no cover - scene invariant
            raise RuntimeError("the contact-force readout assumes elliptic friction cones")
        self._vel_buf = np.zeros(6)
        self._state = np.zeros(pk.PS_SIZE)  # friction coefficient, friction scale (kernels.plant.PS_*)
        self._state[pk.PS_FRICTION] = self.params.sponge.mu_static
        self._state[pk.PS_FRICTION_SCALE] = 1.0
        c = self.params.sponge
        tool = self.params.tool
        law = FoamLaw(c.material, c.pad_thickness, tool.pad_size[0] * tool.pad_size[1])
        self.foam = FoamContact(
            law,
            m,
            self._tcp_site,
            self._table_surface,
            m.joint(SPONGE_COMPRESS_JOINT).id,
            c.layer_stiffness,
            c.layer_damping,
            **(
                {
                    "layer_sites": tuple(m.site(name).id for name in LAYER_SITES),
                    "tilt_joints": (m.joint("sponge_tilt_x").id, m.joint("sponge_tilt_y").id),
                    "conform_rate": c.conform_rate,
                    "corner_sites": tuple(m.site(name).id for name in FACE_CORNER_SITES),
                }
                if c.contact == "face"
                else {}
            ),
        )
        # the plastic touch-down (SpongeContactParams.touchdown) needs the layer's sites of contact "face"
        self._plastic = c.touchdown == "plastic" and c.contact == "face"
        compiled = mujoco_api.AVAILABLE and mujoco_api.DATA_LAYOUT is not None
        self._step_args = self._kernel_step_args() if compiled else None
        self.reset()

    def __deepcopy__(self, memo: dict) -> MocaPlant:
        raise TypeError(
            "MocaPlant cannot be copied: its compiled step holds the addresses of its own MjModel/MjData; make a "
            "new environment (gym.make) instead"
        )

    def __reduce_ex__(self, protocol: object) -> object:
        raise TypeError("MocaPlant cannot be pickled: make a new environment in the other process (gym.make)")

    def kernel_step_args(self) -> tuple | None:
        """The arguments of :func:`vicbench.kernels.plant.physics_step`, the same objects for the plant's life
        (MuJoCo's arrays are views of memory allocated once per ``MjData``); None when compiled code cannot
        call MuJoCo or read its data (:data:`vicbench.kernels.mujoco_api.AVAILABLE`, ``DATA_LAYOUT``): then step
        with :meth:`step`."""
        return self._step_args

    def _kernel_step_args(self) -> tuple:
        m, d = self.model, self.data
        c = self.params.sponge
        par = np.zeros(pk.PP_SIZE)
        par[pk.PP_STRIBECK] = 1.0 if self.params.stribeck_friction else 0.0
        par[pk.PP_MU_STATIC], par[pk.PP_MU_KINETIC], par[pk.PP_STRIBECK_VELOCITY] = (
            c.mu_static, c.mu_kinetic, c.stribeck_velocity
        )  # fmt: skip
        par[pk.PP_SKIN_BODY], par[pk.PP_PAIR] = self._skin_body, self._pair
        par[pk.PP_PLASTIC] = 1.0 if self._plastic else 0.0
        par[pk.PP_NCON] = mujoco_api.DATA_LAYOUT[mujoco_api.DL_NCON]
        foam_par, foam_state = self.foam.kernel_args()
        register_mujoco(m, d)  # the interpreted kernels find the bindings' objects by these addresses
        return (
            m._address, d._address, d.site_xpos, d.qpos, d.qvel, d.qfrc_applied, m.pair_friction,
            foam_par, foam_state, par, self._state, self._vel_buf,
        )  # fmt: skip

    @property
    def friction(self) -> float:
        """The sponge-table friction coefficient of the last step (Stribeck) or of the episode."""
        return float(self._state[pk.PS_FRICTION])

    @property
    def landed(self) -> bool:
        """Whether the layer touched the table at the last step's ``mj_step1`` (the plastic touch-down's memory;
        always False with ``touchdown="inertial"`` or contact ``"corners"``, where nothing reads it)."""
        return bool(self._state[pk.PS_CONTACT] != 0.0)

    @property
    def friction_scale(self) -> float:
        """This episode's multiplier of the friction law (surface variation)."""
        return float(self._state[pk.PS_FRICTION_SCALE])

    # -- episode -------------------------------------------------------------
    def reset(
        self,
        arm_q: np.ndarray | None = None,
        base_pose: np.ndarray | None = None,
        friction_scale: float = 1.0,
        table_offset: float = 0.0,
    ) -> None:
        """Robot at rest in ``arm_q`` (7,) on ``base_pose`` (x, y, yaw); table ``table_offset`` m above nominal.

        ``friction_scale`` multiplies the sponge's friction law for this episode (surface variation).
        """
        self._state[pk.PS_FRICTION_SCALE] = float(friction_scale)
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[3:10] = self.params.arm_init if arm_q is None else arm_q
        if base_pose is not None:
            d.qpos[0:3] = base_pose
        d.ctrl[:] = 0.0
        d.qpos[self._table_qadr] = table_offset
        d.ctrl[self._table_act] = table_offset
        self._state[pk.PS_FRICTION] = self.params.sponge.mu_static * self.friction_scale
        m.pair_friction[self._pair, 0:2] = self.friction
        mujoco.mj_forward(m, d)
        self._state[pk.PS_CONTACT] = 1.0 if self._plastic and d.ncon > 0 else 0.0  # a pad at rest on it has landed
        self.foam.reset()

    # -- readouts ------------------------------------------------------------
    @property
    def time(self) -> float:
        """Simulated time, s."""
        return float(self.data.time)

    @property
    def q(self) -> np.ndarray:
        """(10,) robot configuration [base x, y, yaw, arm 1-7] (a copy)."""
        return self.data.qpos[:10].copy()

    @property
    def qd(self) -> np.ndarray:
        """(10,) robot velocity (a copy)."""
        return self.data.qvel[:10].copy()

    @property
    def tcp_position(self) -> np.ndarray:
        """(3,) TCP position in the world, m."""
        return self.data.site_xpos[self._tcp_site].copy()

    @property
    def table_height(self) -> float:
        """Height of the table's top surface, m."""
        return float(self.data.site_xpos[self._table_surface][2])

    def pad_limit_joints(self) -> np.ndarray:
        """The ids of the pad layer's joints whose limits :meth:`pad_limit` watches."""
        return self._pad_joints.copy()

    def table_surface_site(self) -> int:
        """The id of the table surface's site (its z is the table height)."""
        return int(self._table_surface)

    def table_surface_position(self) -> np.ndarray:
        """A live view (3,) of the table surface site's world position (changes in place with every step)."""
        return self.data.site_xpos[self._table_surface]

    @property
    def table_velocity(self) -> float:
        """Vertical velocity of the table top, m/s."""
        return float(self.data.qvel[self._table_dadr])

    def contact_force(self) -> np.ndarray:
        """(3,) total force the table exerts on the sponge, world frame, N (MuJoCo's contact solver).

        Sign: the force acting on the end-effector, so pressing down on the
        table gives +z (docs/design.md sec. 1). Only the sponge-table pair can
        collide in this scene, so every active contact is one of its points.
        With elliptic cones the contact-frame force of contact i is
        ``efc_force[efc_address[i] : efc_address[i] + 3]`` (normal, tangent 1,
        tangent 2); it acts on geom2 (the table) along +normal.
        """
        d = self.data
        n = d.ncon
        if n == 0:
            return np.zeros(3)
        contacts = d.contact
        address = contacts.efc_address[:n]
        kept = address >= 0  # -1: excluded from the constraints (beyond the margin), no force
        if not kept.all():
            if not kept.any():
                return np.zeros(3)
            address = address[kept]
        f_local = d.efc_force[address[:, None] + self._three]  # (n, 3)
        frames = contacts.frame[:n][kept].reshape(-1, 3, 3)  # rows: normal, tangent 1, tangent 2
        return -(f_local[:, :, None] * frames).sum(axis=(0, 1))

    def pad_limit(self) -> bool:
        """Whether a travel or tilt limit of the pad's contact layer carried force in the last step, or (contact
        ``"face"``) a corner of the undeformed face lay below the table by the densification cap or more
        (:attr:`FoamContact.edge`): the foam is bottomed out there and the table's force is not the law's alone."""
        if self.foam.edge:
            return True
        d = self.data
        if d.nl == 0:
            return False
        n = d.nefc
        rows = (d.efc_type[:n] == mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT) & np.isin(d.efc_id[:n], self._pad_joints)
        return bool(np.any(d.efc_force[:n][rows] != 0.0))

    def in_contact(self) -> bool:
        """Whether sponge and table touch."""
        return self.data.ncon > 0

    # -- actuation -----------------------------------------------------------
    def set_arm_torque(self, tau: np.ndarray) -> None:
        """Command the seven arm torques, N m (MuJoCo clamps to the actuators' ctrlrange too)."""
        self.data.ctrl[self._arm_act] = tau

    def set_base_velocity(self, v: np.ndarray) -> None:
        """Command the base velocity (x, y in m/s, yaw in rad/s), world-aligned joint coordinates."""
        self.data.ctrl[self._base_act] = v

    def set_table_lift(self, offset: float) -> None:
        """Target lift of the table top above its nominal height, m."""
        self.data.ctrl[self._table_act] = offset

    def set_tcp_external_force(self, force: np.ndarray) -> None:
        """External force applied at the TCP body's centre of mass (e.g. a human grasp), world frame, N."""
        self.data.xfrc_applied[self._tcp_body, :3] = force

    # -- time ----------------------------------------------------------------
    def step(self) -> None:
        """One physics step, with the foam law and the Stribeck friction evaluated at the step's start state.

        ``mj_step1`` computes the kinematics of the current state; on the step the layer first touches the table
        its face's normal velocity becomes the table's (the plastic touch-down, ``SpongeContactParams.touchdown``,
        then MuJoCo's velocity stage again); the pad's compression ``d`` (how far the
        undeformed contact face, the TCP, lies below the table surface) and its rate give the foam force,
        written into the contact layer's joint (holder and layer feel it equal and opposite); the friction
        coefficient follows the layer's slip speed; ``mj_step2`` integrates.
        """
        if self._step_args is not None:
            pk.physics_step(*self._step_args)
        else:  # pragma: no cover - a mujoco build without its shared library or a checked data layout
            self.step_bindings()

    def step_bindings(self) -> None:
        """:meth:`step` through MuJoCo's Python bindings and :meth:`FoamContact.apply` (the compiled step's
        oracle, and the path when MuJoCo's library is not available to compiled code)."""
        m, d = self.model, self.data
        mujoco.mj_step1(m, d)
        if self._plastic:
            touching = d.ncon > 0
            if touching and self._state[pk.PS_CONTACT] == 0.0 and self.foam.match_table_velocity(m, d):
                mujoco.mj_fwdVelocity(m, d)
            self._state[pk.PS_CONTACT] = 1.0 if touching else 0.0
        self.foam.apply(m, d)
        if self.params.stribeck_friction:
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, self._skin_body, self._vel_buf, 0)
            vx, vy = self._vel_buf[3], self._vel_buf[4]
            slip = math.sqrt(vx * vx + vy * vy)  # not math.hypot: its last bit differs between Python and libm
            c = self.params.sponge
            u = slip / c.stribeck_velocity  # u * u, not u ** 2 (pow), as the compiled step computes it
            mu = c.mu_kinetic + (c.mu_static - c.mu_kinetic) * math.exp(-(u * u))
            mu *= self.friction_scale
            self._state[pk.PS_FRICTION] = mu
            m.pair_friction[self._pair, 0] = mu
            m.pair_friction[self._pair, 1] = mu
        mujoco.mj_step2(m, d)
