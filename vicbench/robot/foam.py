"""The sponge's normal contact: an explicit foam law the plant applies itself.

The pad is a block of open-cell polyurethane foam of free thickness ``h``
(the pad's z extent, :attr:`vicbench.robot.description.ToolParams.pad_size`)
and footprint area ``A``. Its compression ``d`` is the distance by which the
pad's *undeformed* contact face (the TCP, fixed to the rigid holder) lies
below the table surface; the force the table exerts on the end-effector
through the foam is

.. math::

    F(d, \\dot d, z) = \\max\\Big(0,\\; F_e(d)\\,(1 + c\\,\\dot d)\\,
        \\big(1 - \\beta\\, \\tfrac{1 - z}{2}\\big)\\Big), \\qquad
    \\dot z = \\frac{\\dot d}{\\delta}\\,\\big(1 - z\\,\\mathrm{sgn}\\,\\dot d\\big)

a Hunt-Crossley law (viscous term ``c``, s/m) with rate-independent (Dahl-type)
hysteresis: the branch state ``z`` goes to +1 while the foam is compressed and
to -1 while it is released, over ``delta = hysteresis_strain * h`` of travel,
so the unloading branch is ``1 - beta`` of the loading branch and a foam held
still stays on the branch it came from. ``z`` restarts at +1 at every touch-down.
The elastic loading branch is a smoothed Gibson-Ashby three-regime curve (linear, plateau, densification) of the
strain ``eps = d / h``:

.. math::

    \\sigma(\\varepsilon) = \\sigma_p \\big(1 - e^{-E \\varepsilon / \\sigma_p}\\big)
        + \\sigma_p \\frac{(\\varepsilon / \\varepsilon_D)^2}{1 - \\varepsilon / \\varepsilon_D},
    \\qquad F_e = A\\, \\sigma(d / h)

(initial modulus ``E``, plateau stress ``sigma_p``, densification strain
``eps_D``), continued linearly (C1) beyond ``densification_cap * eps_D``, so
the explicit force stays integrable at the 1 ms physics step.

Properties the tests measure inside the simulator: ``F >= 0`` always (no
sticky force at separation), ``F(0, .) = 0``, the quasi-static loading curve
is ``F_e``, and a drop of a rigid body on the pad has the restitution the law
predicts (:func:`drop_restitution`, an ODE integration of the law alone).

How the plant applies it (:class:`FoamContact`): the pad's contact layer
(``sponge_skin``) rides on a slide joint along its own normal; the law's force
is written each physics step into that joint's generalised force, so it acts
between holder and layer with equal and opposite forces, and the layer rests
on the table through a *stiff* MuJoCo contact that carries this force to the
table and provides the friction cone (Stribeck, stick-slip). Because ``d`` is
measured from the holder, not from the layer, the penetration of that stiff
contact does not enter the law: the force-compression curve the robot feels is
the documented one whatever MuJoCo's contact softness.

The layer touches the table at one point, the centre of its face (contact ``"face"``, the default), and while
it touches the plant holds its face flat on the table with a torque on its two tilt joints (a stiff, damped
rotational servo, ``conform_rate``): a foam's face conforms to the surface it is pressed on. Its slide
then runs along the table's normal and its shear joints in the table's plane, so the table's normal force is
the law's, and no contact point ever changes (a box resting on its corners rocks, lands on one or two of them
and then all four, and each landing puts the layer's inertia on the table: ``docs/contact.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from vicbench.errors import ConfigError
from vicbench.kernels import foam as fk
from vicbench.validation import check_range, declared, validate_fields

__all__ = ["SPONGE_PRESETS", "FoamContact", "FoamLaw", "FoamMaterial", "drop_restitution", "sponge_preset"]


@dataclass(frozen=True)
class FoamMaterial:
    """Measured properties of the pad's foam (sources: docs/contact.md).

    Attributes:
        plateau_stress: ``sigma_p`` of the law, Pa, chosen so that the stress at 40 % compression equals the
            foam's rated compression load deflection (CLD 40 %); see :meth:`from_cld40`.
        youngs_modulus: initial modulus ``E``, Pa.
        densification_strain: ``eps_D`` (Gibson-Ashby: ``1 - 1.4 rho*/rho_s``).
        hysteresis: ``beta``, fraction of the loading force lost on unloading (quasi-static cyclic loss).
        viscous: Hunt-Crossley ``c``, s/m.
        hysteresis_strain: travel over which the foam turns from its loading to its unloading branch,
            as a fraction of the thickness.
        densification_cap: fraction of ``eps_D`` beyond which the curve continues linearly.
    """

    # Defaults: the "sponge" preset (FoamMaterial.from_cld40(2800.0, 25.0, hysteresis=0.35, ball_rebound=0.55)).
    plateau_stress: float = declared(2173.2764202888634, low=10.0, high=1e6)
    youngs_modulus: float = declared(43465.528405777266, low=10.0, high=1e8)
    densification_strain: float = declared(0.9708333333333333, low=0.1, high=1.0)
    hysteresis: float = declared(0.35, low=0.0, high=0.95)
    viscous: float = declared(0.02455964833900388, low=0.0, high=100.0)
    hysteresis_strain: float = declared(0.01, low=1e-4, high=0.2)
    densification_cap: float = declared(0.9, low=0.5, high=0.99)

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.youngs_modulus < self.plateau_stress:
            raise ConfigError(
                f"FoamMaterial.youngs_modulus: {self.youngs_modulus} must be >= plateau_stress {self.plateau_stress}"
            )

    @staticmethod
    def stress_ratio(strain: float, modulus_ratio: float, densification_strain: float) -> float:
        """``sigma(eps) / sigma_p`` of the loading branch below the cap (``modulus_ratio = E / sigma_p``)."""
        r = strain / densification_strain
        return 1.0 - math.exp(-modulus_ratio * strain) + r * r / (1.0 - r)

    @classmethod
    def from_cld40(
        cls,
        cld40: float,
        density: float,
        *,
        solid_density: float = 1200.0,
        buckling_ratio: float = 0.05,
        hysteresis: float = 0.35,
        ball_rebound: float = 0.55,
    ) -> FoamMaterial:
        """A foam from its rated CLD 40 % (Pa), density (kg/m^3), hysteresis loss and ball rebound.

        Gibson-Ashby's relations give ``eps_D = 1 - 1.4 density / solid_density`` and the plateau
        (elastic-buckling) stress as ``buckling_ratio`` times the initial modulus (``sigma_el ~ 0.05 E``
        for open-cell elastomeric foams); ``sigma_p`` is then scaled so that ``sigma(0.4) = cld40``
        exactly. The viscous term follows from the ball-rebound resilience test (ISO 8307 / ASTM D3574
        test H: a steel ball dropped from 0.5 m, rebound height fraction ``ball_rebound = e^2``): the
        hysteresis alone returns ``1 - hysteresis`` of the impact energy, and the Hunt-Crossley term
        loses ``2 c v`` of it at impact speed ``v`` (small-damping result), so
        ``c = (1 - ball_rebound / (1 - hysteresis)) / (2 v)`` with ``v = sqrt(2 g 0.5 m)``.
        """
        check_range("FoamMaterial.cld40", cld40, 10.0, 1e6)
        check_range("FoamMaterial.density", density, 1.0, 0.5 * solid_density)
        check_range("FoamMaterial.hysteresis", hysteresis, 0.0, 0.95)
        check_range("FoamMaterial.ball_rebound", ball_rebound, 0.0, 1.0 - hysteresis)
        viscous = (1.0 - ball_rebound / (1.0 - hysteresis)) / (2.0 * math.sqrt(2.0 * 9.81 * 0.5))
        eps_d = 1.0 - 1.4 * density / solid_density
        ratio = 1.0 / buckling_ratio
        sigma_p = cld40 / cls.stress_ratio(0.4, ratio, eps_d)
        return cls(
            plateau_stress=sigma_p,
            youngs_modulus=ratio * sigma_p,
            densification_strain=eps_d,
            hysteresis=hysteresis,
            viscous=viscous,
        )


class FoamLaw:
    """The force law of a foam pad of thickness ``thickness`` m and area ``area`` m^2 (see the module docstring)."""

    __slots__ = (
        "_a",
        "_cap_d",
        "_cap_f",
        "_cap_slope",
        "_delta",
        "_e_ratio",
        "_eps_d",
        "_h",
        "_sigma_p",
        "area",
        "material",
    )

    def __init__(self, material: FoamMaterial, thickness: float, area: float) -> None:
        check_range("FoamLaw.thickness", thickness, 1e-3, 0.5)
        check_range("FoamLaw.area", area, 1e-6, 1.0)
        self.material = material
        self.area = float(area)
        self._h = float(thickness)
        self._sigma_p = material.plateau_stress
        self._e_ratio = material.youngs_modulus / material.plateau_stress
        self._eps_d = material.densification_strain
        self._a = self.area * self._sigma_p
        self._delta = material.hysteresis_strain * self._h
        cap = material.densification_cap * self._eps_d
        self._cap_d = cap * self._h
        self._cap_f = self._a * FoamMaterial.stress_ratio(cap, self._e_ratio, self._eps_d)
        self._cap_slope = self.tangent_stiffness(self._cap_d * (1.0 - 1e-12))

    @property
    def thickness(self) -> float:
        """Free thickness ``h`` of the pad, m."""
        return self._h

    @property
    def cap_compression(self) -> float:
        """Compression beyond which the loading curve is linear, m."""
        return self._cap_d

    def elastic(self, d: float) -> float:
        """Loading branch ``F_e(d)``, N (0 for ``d <= 0``)."""
        if d <= 0.0:
            return 0.0
        if d >= self._cap_d:
            return self._cap_f + self._cap_slope * (d - self._cap_d)
        eps = d / self._h
        r = eps / self._eps_d
        return self._a * (1.0 - math.exp(-self._e_ratio * eps) + r * r / (1.0 - r))

    def tangent_stiffness(self, d: float) -> float:
        """``dF_e/dd`` of the loading branch, N/m."""
        if d <= 0.0:
            return 0.0
        if d >= self._cap_d:
            return self._cap_slope
        eps = d / self._h
        r = eps / self._eps_d
        ds_de = self._e_ratio * math.exp(-self._e_ratio * eps) + (2.0 * r - r * r) / ((1.0 - r) ** 2 * self._eps_d)
        return self._a * ds_de / self._h

    def force(self, d: float, d_rate: float, branch: float = 1.0) -> float:
        """Normal force ``F(d, d', z)`` the table exerts through the foam, N (``>= 0``).

        ``d``: compression, m (> 0 in contact); ``d_rate``: its rate, m/s (> 0 while compressing);
        ``branch``: the hysteresis state ``z`` in [-1, 1] (+1 loading, -1 unloading; :meth:`next_branch`).
        """
        if d <= 0.0:
            return 0.0
        m = self.material
        f = self.elastic(d) * (1.0 + m.viscous * d_rate) * (1.0 - 0.5 * m.hysteresis * (1.0 - branch))
        return f if f > 0.0 else 0.0

    def next_branch(self, branch: float, step: float) -> float:
        """The hysteresis state after the compression changes by ``step`` m (exact solution of z's ODE)."""
        if step > 0.0:
            return 1.0 - (1.0 - branch) * math.exp(-step / self._delta)
        if step < 0.0:
            return -1.0 + (1.0 + branch) * math.exp(step / self._delta)
        return branch

    def kernel_params(self) -> np.ndarray:
        """The law's constants in the layout of :mod:`vicbench.kernels.foam` (``FP_H`` .. ``FP_DELTA``)."""
        p = np.zeros(fk.FP_LAYER_K)
        p[fk.FP_H], p[fk.FP_A], p[fk.FP_E_RATIO], p[fk.FP_EPS_D] = self._h, self._a, self._e_ratio, self._eps_d
        p[fk.FP_CAP_D], p[fk.FP_CAP_F], p[fk.FP_CAP_SLOPE] = self._cap_d, self._cap_f, self._cap_slope
        p[fk.FP_VISCOUS], p[fk.FP_HYSTERESIS] = self.material.viscous, self.material.hysteresis
        p[fk.FP_DELTA] = self._delta
        return p

    def compression_at(self, force: float) -> float:
        """Compression ``d`` at which the loading branch carries ``force`` N (bisection), m."""
        if force <= 0.0:
            return 0.0
        lo, hi = 0.0, self._cap_d
        while self.elastic(hi) < force:
            hi *= 2.0
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if self.elastic(mid) < force:
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)


class FoamContact:
    """Applies a :class:`FoamLaw` in a MuJoCo model, between ``mj_step1`` and ``mj_step2`` of every step.

    Args:
        law: the pad's force law.
        model: the compiled model.
        face_site: site at the centre of the pad's *undeformed* contact face, fixed to the rigid holder.
        surface_site: site on the surface the pad presses on (its z is the surface height).
        layer_joint: slide joint of the pad's contact layer along the pad's normal (+ towards the surface).
        layer_stiffness, layer_damping: the light spring that holds the layer at rest out of contact.
        layer_sites: sites on the layer (the centre of its face, a point along its x, one along its y) and
        tilt_joints: its two hinge joints (about its x and y), and
        corner_sites: four sites at the corners of the undeformed face (fixed to the holder): given all three,
            the face is held flat on the table while it touches (see the module docstring), and :attr:`edge`
            says when a corner of the face lies deeper below the surface than the foam's densification cap
            (the pad bottomed out at that edge); omitted, the tilts are left to the contacts.
        conform_rate: that servo's natural frequency times the physics step, critically damped, both on the
            layer's own rotational inertia about its centre of mass (0: no servo). About the hinge (the face's
            centre, h/2 from it) the inertia is larger, so the real rate is lower and the damping ratio below 1
            (about 0.83 and 0.90 about x and y at 30 mm, 0.61 about x at 80 mm); the explicit step is stable below 2.

    After :meth:`apply`: ``compression`` (m), ``compression_rate`` (m/s), ``force`` (N, the law's value,
    0 out of contact), ``branch`` (the hysteresis state) and :attr:`edge` describe the step about to be
    integrated.
    """

    __slots__ = (
        "_conform",
        "_face",
        "_layer_q",
        "_layer_v",
        "_surface",
        "_vel",
        "law",
        "layer_damping",
        "layer_stiffness",
        "state",
    )

    def __init__(
        self,
        law: FoamLaw,
        model: mujoco.MjModel,
        face_site: int,
        surface_site: int,
        layer_joint: int,
        layer_stiffness: float,
        layer_damping: float,
        layer_sites: tuple[int, int, int] | None = None,
        tilt_joints: tuple[int, int] | None = None,
        conform_rate: float = 0.5,
        corner_sites: tuple[int, int, int, int] | None = None,
    ) -> None:
        if model.jnt_type[layer_joint] != mujoco.mjtJoint.mjJNT_SLIDE:
            raise ConfigError("FoamContact.layer_joint: the pad's contact layer must ride on a slide joint")
        if not (layer_sites is None) == (tilt_joints is None) == (corner_sites is None):
            raise ConfigError(
                "FoamContact: give layer_sites, tilt_joints and corner_sites (the face is held flat) or none of them"
            )
        self._conform = np.zeros(fk.FP_SIZE - fk.FP_CONFORM)
        check_range("FoamContact.conform_rate", conform_rate, 0.0, 1.0)
        if layer_sites is not None and tilt_joints is not None:
            body = int(model.site_bodyid[layer_sites[0]])
            if any(int(model.site_bodyid[s]) != body for s in layer_sites) or any(
                model.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE or int(model.jnt_bodyid[j]) != body
                for j in tilt_joints
            ):
                raise ConfigError("FoamContact.layer_sites/tilt_joints: three sites and two hinges of one body")
            omega = conform_rate / float(model.opt.timestep)
            rot = np.zeros(9)
            mujoco.mju_quat2Mat(rot, model.body_iquat[body])
            rot = rot.reshape(3, 3)  # the principal axes (MuJoCo orders them by size) in the layer's frame
            inertia = np.diag(rot @ np.diag(model.body_inertia[body]) @ rot.T)  # about the layer's x, y, z
            k = self._conform
            k[0] = 1.0
            k[1:4] = layer_sites
            k[4] = body
            k[5], k[6] = model.jnt_dofadr[tilt_joints[0]], model.jnt_dofadr[tilt_joints[1]]
            k[7], k[8] = inertia[0] * omega * omega, 2.0 * inertia[0] * omega
            k[9], k[10] = inertia[1] * omega * omega, 2.0 * inertia[1] * omega
            k[11] = -float(model.body_subtreemass[body]) * float(model.opt.gravity[2])
            k[12] = float(np.linalg.norm(model.site_pos[layer_sites[1]] - model.site_pos[layer_sites[0]]))
            k[13] = float(np.linalg.norm(model.site_pos[layer_sites[2]] - model.site_pos[layer_sites[0]]))
            k[14:18] = corner_sites
        self.law = law
        self._face, self._surface = int(face_site), int(surface_site)
        self._layer_q = int(model.jnt_qposadr[layer_joint])
        self._layer_v = int(model.jnt_dofadr[layer_joint])
        self.layer_stiffness, self.layer_damping = float(layer_stiffness), float(layer_damping)
        self._vel = np.zeros(6)
        self.state = np.zeros(fk.FS_SIZE)
        """The running state (``kernels.foam.FS_*``): compression, its rate, force, branch, the edge flag; the
        compiled plant step writes it in place."""
        self.reset()

    @property
    def compression(self) -> float:
        """Compression ``d`` of the step about to be integrated, m."""
        return float(self.state[fk.FS_COMPRESSION])

    @property
    def compression_rate(self) -> float:
        """Its rate, m/s."""
        return float(self.state[fk.FS_RATE])

    @property
    def force(self) -> float:
        """The law's normal force, N (0 out of contact)."""
        return float(self.state[fk.FS_FORCE])

    @property
    def edge(self) -> bool:
        """Whether a corner of the holder's undeformed face lies below the surface by the densification cap or
        more (the pad bottomed out at an edge; contact ``"face"`` only, else False)."""
        return bool(self.state[fk.FS_EDGE] != 0.0)

    @property
    def branch(self) -> float:
        """The hysteresis state ``z``."""
        return float(self.state[fk.FS_BRANCH])

    def kernel_args(self) -> tuple[np.ndarray, np.ndarray]:
        """The constants (``kernels.foam.FP_*``) and the running state (``FS_*``, :attr:`state` itself) of
        :func:`vicbench.kernels.foam.apply_foam`."""
        par = np.zeros(fk.FP_SIZE)
        par[: fk.FP_LAYER_K] = self.law.kernel_params()
        par[fk.FP_LAYER_K] = self.layer_stiffness
        par[fk.FP_LAYER_D] = self.layer_damping
        par[fk.FP_FACE_SITE] = self._face
        par[fk.FP_SURFACE_SITE] = self._surface
        par[fk.FP_LAYER_QADR] = self._layer_q
        par[fk.FP_LAYER_DADR] = self._layer_v
        par[fk.FP_CONFORM :] = self._conform
        return par, self.state

    def reset(self) -> None:
        """Forget the contact history (call after ``mj_resetData``)."""
        self.state[:] = (0.0, 0.0, 0.0, 1.0, 0.0)

    def apply(self, model: mujoco.MjModel, data: mujoco.MjData) -> float:
        """Evaluate the law at the current state (kinematics from ``mj_step1``) and write it; return the force."""
        buf = self._vel
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_SITE, self._surface, buf, 0)
        surface_vz = buf[5]
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_SITE, self._face, buf, 0)
        depth = float(data.site_xpos[self._surface][2] - data.site_xpos[self._face][2])
        rate = float(surface_vz - buf[5])
        st = self.state
        if depth > 0.0:
            # Hysteresis state: +1 at touch-down, then driven by the change of compression.
            previous = float(st[fk.FS_COMPRESSION])
            z = self.law.next_branch(float(st[fk.FS_BRANCH]), depth - previous) if previous > 0.0 else 1.0
            f = self.law.force(depth, rate, z)
            data.qfrc_applied[self._layer_v] = f
            st[fk.FS_BRANCH] = z
        else:
            f = 0.0
            rest = -self.layer_stiffness * data.qpos[self._layer_q] - self.layer_damping * data.qvel[self._layer_v]
            if self._conform[0] != 0.0:  # the layer's weight along its slide, held by the holder
                rest += self._conform[11] * self._layer_normal_z(data)
            data.qfrc_applied[self._layer_v] = rest
        if self._conform[0] != 0.0:
            self._conform_face(model, data, depth)
            surface_z = data.site_xpos[self._surface][2]
            edge = 0.0
            for k in range(4):
                if surface_z - data.site_xpos[int(self._conform[14 + k])][2] >= self.law.cap_compression:
                    edge = 1.0
            st[fk.FS_EDGE] = edge
        st[fk.FS_COMPRESSION], st[fk.FS_RATE], st[fk.FS_FORCE] = depth, rate, f
        return f

    def match_table_velocity(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        """The plastic touch-down (oracle of :func:`vicbench.kernels.foam.match_table_velocity`, contact ``"face"``):
        the layer's face takes the table's normal velocity through the layer's slide, unless face and table do not
        approach or the layer's normal is tipped 60 deg or more from the table's; whether ``qvel`` changed."""
        buf = self._vel
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_SITE, self._surface, buf, 0)
        surface_vz = float(buf[5])
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_SITE, int(self._conform[1]), buf, 0)
        closing = surface_vz - float(buf[5])
        nz = self._layer_normal_z(data)
        if closing <= 0.0 or nz > -0.5:
            return False
        data.qvel[self._layer_v] = float(data.qvel[self._layer_v]) + closing / nz
        return True

    def _layer_axes(self, data: mujoco.MjData) -> tuple[float, float, float, float, float, float]:
        """The layer's x and y directions, unnormalised (oracle of :func:`vicbench.kernels.foam.layer_axes`)."""
        k, p = self._conform, data.site_xpos
        c, i, j = int(k[1]), int(k[2]), int(k[3])
        x0, x1, x2 = float(p[i, 0] - p[c, 0]), float(p[i, 1] - p[c, 1]), float(p[i, 2] - p[c, 2])
        y0, y1, y2 = float(p[j, 0] - p[c, 0]), float(p[j, 1] - p[c, 1]), float(p[j, 2] - p[c, 2])
        return x0, x1, x2, y0, y1, y2

    def _layer_normal_z(self, data: mujoco.MjData) -> float:
        """World z of the layer's normal (oracle of :func:`vicbench.kernels.foam.layer_normal_z`)."""
        x0, x1, _, y0, y1, _ = self._layer_axes(data)
        k = self._conform
        return (x0 * y1 - x1 * y0) / (float(k[12]) * float(k[13]))

    def _conform_face(self, model: mujoco.MjModel, data: mujoco.MjData, depth: float) -> None:
        """The face-conforming torque (oracle of :func:`vicbench.kernels.foam.conform_face`, the same operations)."""
        k = self._conform
        tx, ty = int(k[5]), int(k[6])
        if depth <= 0.0:
            data.qfrc_applied[tx] = 0.0
            data.qfrc_applied[ty] = 0.0
            return
        x0, x1, x2, y0, y1, y2 = self._layer_axes(data)
        lx = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
        ly = math.sqrt(y0 * y0 + y1 * y1 + y2 * y2)
        x0, x1, x2 = x0 / lx, x1 / lx, x2 / lx
        y0, y1, y2 = y0 / ly, y1 / ly, y2 / ly
        n0 = x1 * y2 - x2 * y1
        n1 = x2 * y0 - x0 * y2
        buf = self._vel
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, int(k[4]), buf, 0)
        ex = -x0 * n1 + x1 * n0
        ey = -y0 * n1 + y1 * n0
        wx = x0 * buf[0] + x1 * buf[1] + x2 * buf[2]
        wy = y0 * buf[0] + y1 * buf[1] + y2 * buf[2]
        data.qfrc_applied[tx] = k[7] * ex - k[8] * wx
        data.qfrc_applied[ty] = k[9] * ey - k[10] * wy


def drop_restitution(law: FoamLaw, mass: float, speed: float, gravity: float = 0.0) -> tuple[float, float]:
    """Restitution and peak force of a rigid body of ``mass`` kg hitting the pad at ``speed`` m/s.

    ``gravity`` defaults to 0: the robot's controller compensates the end-effector's weight, so an
    end-effector of Cartesian mass ``mass`` meets the pad as a free body. Integrates
    ``m d'' = m g - F(d, d')`` (``d`` the compression, from ``d = 0``, ``d' = speed``) with an
    adaptive Runge-Kutta method until the body leaves the pad; returns ``(e, peak_force)`` with
    ``e = exit speed / impact speed``. This is the law's own prediction, independent of MuJoCo.
    """
    from scipy.integrate import solve_ivp

    check_range("drop_restitution.mass", mass, 1e-3, 1e4)
    check_range("drop_restitution.speed", speed, 1e-4, 10.0)

    delta = law.material.hysteresis_strain * law.thickness

    def rhs(_t: float, y: np.ndarray) -> list[float]:
        d, v, z = y
        dz = (v / delta) * (1.0 - z * math.copysign(1.0, v)) if v != 0.0 else 0.0
        return [v, gravity - law.force(d, v, min(1.0, max(-1.0, z))) / mass, dz]

    def leave(_t: float, y: np.ndarray) -> float:
        return y[0]

    leave.terminal = True  # type: ignore[attr-defined]
    leave.direction = -1  # type: ignore[attr-defined]
    sol = solve_ivp(rhs, (0.0, 5.0), [1e-12, speed, 1.0], events=leave, max_step=1e-4, rtol=1e-9, atol=1e-12)
    if sol.status != 1:
        raise ConfigError("drop_restitution: the body did not leave the pad within 5 s (it comes to rest on it)")
    exit_speed = -float(sol.y_events[0][0][1])
    peak = max(law.force(d, v, z) for d, v, z in zip(sol.y[0], sol.y[1], np.clip(sol.y[2], -1, 1), strict=True))
    return exit_speed / speed, peak


SPONGE_PRESETS: dict[str, tuple[FoamMaterial, float]] = {
    # name: (material, free thickness h in m); sources and arithmetic in docs/contact.md.
    "sponge": (FoamMaterial.from_cld40(2800.0, 25.0, hysteresis=0.35, ball_rebound=0.55), 0.03),
    "stiff_pad": (FoamMaterial.from_cld40(5000.0, 40.0, hysteresis=0.25, ball_rebound=0.60), 0.02),
    "soft_foam": (FoamMaterial.from_cld40(1500.0, 20.0, hysteresis=0.40, ball_rebound=0.50), 0.04),
}
"""Named pads for sensitivity studies: the default kitchen sponge, a stiffer pad and a softer, thicker foam."""


def sponge_preset(name: str) -> tuple[FoamMaterial, float]:
    """``(material, thickness)`` of a named preset of :data:`SPONGE_PRESETS`."""
    try:
        return SPONGE_PRESETS[name]
    except KeyError:
        raise ConfigError(f"sponge preset: {name!r} is not one of {sorted(SPONGE_PRESETS)}") from None
