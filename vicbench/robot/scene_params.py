"""Typed parameters of the simulated plant (MuJoCo side)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from vicbench.errors import ConfigError
from vicbench.robot.description import BaseParams, ToolParams
from vicbench.robot.foam import SPONGE_PRESETS, FoamMaterial, sponge_preset
from vicbench.validation import check_range, declared, validate_fields

PANDA_TORQUE_LIMITS: tuple[float, ...] = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)
"""Franka Panda joint torque limits, N m (Franka's published control parameters)."""

PANDA_READY: tuple[float, ...] = (0.0, -0.35, 0.0, -2.35, 0.0, 2.0, 0.785398163397)
"""Initial arm configuration: tool pointing down, elbow up, above the table."""


@dataclass(frozen=True)
class SpongeContactParams:
    """The sponge: a foam pad with an explicit normal law, shear compliance and Stribeck friction.

    Normal force: the foam law of :mod:`vicbench.robot.foam` (``foam`` material, free thickness
    ``thickness`` m; both default to the named ``preset``, see :data:`vicbench.robot.foam.SPONGE_PRESETS`),
    applied by the plant every physics step between the rigid holder and the pad's contact layer
    (``sponge_skin``, a slide joint along the layer's own normal). The layer rests on the table through a MuJoCo
    contact (time constant ``contact_timeconst`` s, damping ratio ``contact_dampratio``, impedance ramping from
    ``contact_impedance[0]`` to ``[1]`` over ``[2]`` m of the layer's penetration) that carries the law's force
    to the table and provides the friction cone. The law is evaluated on the holder's position, so this
    contact's softness does not enter the force-compression curve; a contact that is hard from first touch
    (impedance 0.99) makes the 30 g layer chatter on the table and stick-slip by itself at every speed
    (measured by ``experiments/contact_ablation.py``); out of contact a light spring (``layer_stiffness`` N/m,
    ``layer_damping`` N s/m) holds the layer at its rest position on the holder. The layer first tilts against
    the holder about the centre of the pad's face, about tool x and y (``tilt_stiffness`` N m/rad,
    ``tilt_damping`` N m s/rad), so that its face can lie flat on the table as a foam's does when the holder
    tilts (held there by the face-conforming torque below, or, contact ``"corners"``, by the box's corners), and
    its compression slide then runs along the table's normal: the table's normal force is the law's however
    the holder is tipped. The layer's stops are where the foam is bottomed out: the slide at 95 % of the
    thickness, a tilt where an edge of the pad reaches the foam's densification cap with the face's centre on
    the surface (:func:`vicbench.robot.mujoco_model.tilt_limit`); and (contact ``"face"``) an edge is bottomed
    out when a corner of the undeformed face lies below the table by the densification cap or more. The record's
    ``pad_limit`` says when a stop carries force or an edge is bottomed out.

    Contact (``contact``): ``"face"`` (default) carries the layer on the table at one point, the centre of its
    face, and keeps the face flat on the table by a torque the plant applies on the layer's tilt joints while it
    touches (the foam's face conforming to the surface; :class:`vicbench.robot.foam.FoamContact`: a critically
    damped servo of natural frequency ``conform_rate`` / timestep on the layer's rotational inertia about its
    centre of mass, 0 to switch it off);
    ``"corners"`` lets the layer's box rest on the table by its corner contacts, which switch as the layer rocks
    and carry its inertia to the table (up to 20 N off the law; ``docs/contact.md``): kept as the ablation.

    Touch-down (``touchdown``, contact ``"face"``): ``"plastic"`` (default) gives the layer's face the table's
    normal velocity on the step the layer first touches the table, as the law's massless face would come to rest
    on the surface (a real pad's face is a skin of cells of a fraction of a gram, not the layer's whole
    ``ToolParams.skin_mass``); ``"inertial"`` lets the contact stop the layer's whole mass, which puts its
    momentum on the table in one tick (about 5 N above the law at 0.35 m/s for 30 g; ``docs/contact.md``): kept
    as the ablation.

    Shear: the layer shears against the holder along its own x and y (``shear_stiffness``, ``shear_damping``).

    Friction falls from ``mu_static`` at rest to ``mu_kinetic`` when sliding faster than a few
    ``stribeck_velocity``: mu(v) = mu_k + (mu_s - mu_k) exp(-(v / v_s)^2), updated every physics step from the
    layer's slip velocity; MuJoCo's no-slip pass (``noslip_iterations`` in the scene) removes the creep a soft
    friction constraint would otherwise allow, so the layer truly sticks. Pressing hard while sliding, the
    layer sticks while the shear spring loads, then slips: stick-slip.
    """

    preset: str = declared("sponge", choices=tuple(SPONGE_PRESETS))
    foam: FoamMaterial | None = None
    thickness: float | None = declared(None, low=0.005, high=0.1)
    mu_static: float = declared(0.9, low=0.0, high=3.0)
    mu_kinetic: float = declared(0.55, low=0.0, high=3.0)
    stribeck_velocity: float = declared(0.004, low=1e-5, high=1.0)
    shear_stiffness: float = declared(6000.0, low=1.0, high=1e7)
    shear_damping: float = declared(1.5, low=0.0, high=1e5)
    contact_timeconst: float = declared(0.002, low=1e-4, high=0.05)
    contact_dampratio: float = declared(1.0, low=0.1, high=10.0)
    contact_impedance: tuple[float, float, float] = declared((0.5, 0.95, 0.005), low=1e-5, high=0.9999)
    layer_stiffness: float = declared(1000.0, low=1.0, high=1e5)
    layer_damping: float = declared(5.0, low=0.0, high=1e3)
    tilt_stiffness: float = declared(0.5, low=1e-3, high=1e3)
    tilt_damping: float = declared(0.005, low=0.0, high=10.0)
    friction_timeconst: float = declared(0.002, low=1e-4, high=1.0)
    contact: str = declared("face", choices=("face", "corners"))
    conform_rate: float = declared(0.5, low=0.0, high=1.0)
    touchdown: str = declared("plastic", choices=("plastic", "inertial"))

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.mu_static < self.mu_kinetic:
            raise ConfigError(
                f"SpongeContactParams.mu_static: {self.mu_static} must be >= mu_kinetic {self.mu_kinetic}"
            )
        d_min, d_max, width = self.contact_impedance
        if not (d_min <= d_max and width <= 0.05):
            raise ConfigError(
                "SpongeContactParams.contact_impedance: expected (d_min, d_max, width) with d_min <= d_max and "
                f"width <= 0.05 m, got {self.contact_impedance!r}"
            )

    @property
    def material(self) -> FoamMaterial:
        """The foam in use: ``foam`` if given, else the preset's."""
        return self.foam if self.foam is not None else sponge_preset(self.preset)[0]

    @property
    def pad_thickness(self) -> float:
        """Free thickness of the pad, m: ``thickness`` if given, else the preset's."""
        return self.thickness if self.thickness is not None else sponge_preset(self.preset)[1]


@dataclass(frozen=True)
class SceneParams:
    """Everything the MuJoCo plant is built from.

    ``timestep`` is the physics step: 1 ms, one physics step per 1 kHz control
    tick, with MuJoCo's ``implicitfast`` integrator so that the stiff
    velocity servos of the base and the table lift are integrated implicitly
    (stable at this step); the sponge contact's time constants are kept at
    least twice the step, as MuJoCo's soft-contact model requires. The pad's
    thickness (``tool.pad_size[2]``) is set from the sponge's foam.
    """

    timestep: float = 0.001
    tool: ToolParams = field(default_factory=ToolParams)
    base: BaseParams = field(default_factory=BaseParams)
    sponge: SpongeContactParams = field(default_factory=SpongeContactParams)
    torque_limits: tuple[float, ...] = PANDA_TORQUE_LIMITS
    arm_init: tuple[float, ...] = PANDA_READY
    table_height: float = 0.72
    stribeck_friction: bool = True

    def __post_init__(self) -> None:
        check_range("SceneParams.timestep", self.timestep, 1e-4, 0.002)
        if not isinstance(self.sponge, SpongeContactParams):
            raise ConfigError(f"SceneParams.sponge: expected SpongeContactParams, got {type(self.sponge).__name__}")
        if not isinstance(self.tool, ToolParams):
            raise ConfigError(f"SceneParams.tool: expected ToolParams, got {type(self.tool).__name__}")
        # The pad is as thick as its foam: the sponge is the one source of the pad's z extent.
        h = self.sponge.pad_thickness
        if self.tool.pad_size[2] != h:
            object.__setattr__(self, "tool", dataclasses.replace(self.tool, pad_size=(*self.tool.pad_size[:2], h)))
        for name in ("contact_timeconst", "friction_timeconst"):
            value = getattr(self.sponge, name)
            if value < 2.0 * self.timestep:
                raise ConfigError(f"SceneParams.sponge.{name}: {value} must be >= 2 * timestep = {2 * self.timestep}")
        if len(self.torque_limits) != 7 or any(t <= 0 for t in self.torque_limits):
            raise ConfigError(f"SceneParams.torque_limits: expected 7 positive values, got {self.torque_limits!r}")
        if len(self.arm_init) != 7:
            raise ConfigError(f"SceneParams.arm_init: expected 7 joint angles, got {self.arm_init!r}")
        check_range("SceneParams.table_height", self.table_height, 0.4, 1.1)
