"""Typed parameters of the simulated plant (MuJoCo side)."""

from __future__ import annotations

from dataclasses import dataclass, field

from vicbench.errors import ConfigError
from vicbench.robot.description import BaseParams, ToolParams
from vicbench.validation import check_range

PANDA_TORQUE_LIMITS: tuple[float, ...] = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)
"""Franka Panda joint torque limits, N m (Franka's published control parameters)."""

PANDA_READY: tuple[float, ...] = (0.0, -0.35, 0.0, -2.35, 0.0, 2.0, 0.785398163397)
"""Initial arm configuration: tool pointing down, elbow up, above the table."""


@dataclass(frozen=True)
class SpongeContactParams:
    """The sponge: a compliant contact layer with Stribeck friction on the table.

    The pad's contact layer (``sponge_skin``, see :class:`ToolParams`) moves
    against the rigid holder on three spring-damper slide joints: compression
    along the tool axis (``compress_stiffness`` N/m, ``compress_damping``
    N s/m, at most ``compress_range`` m) and shear along tool x and y
    (``shear_stiffness``, ``shear_damping``). The layer-table contact is
    MuJoCo's soft contact (time constant ``timeconst`` s, impedance ramping
    from ``impedance_min`` to ``impedance_max`` over ``softness_depth`` m of
    compression: soft at first touch, stiffer when squeezed, as foam is);
    MuJoCo's no-slip pass (``noslip_iterations`` in the scene) removes the
    creep a soft friction constraint would otherwise allow, so the layer truly
    sticks.

    Friction falls from ``mu_static`` at rest to ``mu_kinetic`` when sliding
    faster than a few ``stribeck_velocity``: mu(v) = mu_k + (mu_s - mu_k)
    exp(-(v / v_s)^2), updated every physics step from the layer's slip
    velocity. Pressing hard while sliding, the layer sticks while the shear
    spring loads, then slips: stick-slip.
    """

    mu_static: float = 0.9
    mu_kinetic: float = 0.55
    stribeck_velocity: float = 0.004
    compress_stiffness: float = 4000.0
    compress_damping: float = 20.0
    compress_range: float = 0.025
    shear_stiffness: float = 6000.0
    shear_damping: float = 1.5
    timeconst: float = 0.02
    dampratio: float = 1.0
    impedance_min: float = 0.1
    impedance_max: float = 0.9
    softness_depth: float = 0.02
    friction_timeconst: float = 0.002

    def __post_init__(self) -> None:
        check_range("SpongeContactParams.mu_kinetic", self.mu_kinetic, 0.0, 3.0)
        check_range("SpongeContactParams.mu_static", self.mu_static, self.mu_kinetic, 3.0)
        check_range("SpongeContactParams.stribeck_velocity", self.stribeck_velocity, 1e-5, 1.0)
        check_range("SpongeContactParams.compress_stiffness", self.compress_stiffness, 1.0, 1e7)
        check_range("SpongeContactParams.compress_damping", self.compress_damping, 0.0, 1e5)
        check_range("SpongeContactParams.compress_range", self.compress_range, 1e-4, 0.2)
        check_range("SpongeContactParams.shear_stiffness", self.shear_stiffness, 1.0, 1e7)
        check_range("SpongeContactParams.shear_damping", self.shear_damping, 0.0, 1e5)
        check_range("SpongeContactParams.timeconst", self.timeconst, 1e-4, 1.0)
        check_range("SpongeContactParams.dampratio", self.dampratio, 0.05, 10.0)
        check_range("SpongeContactParams.softness_depth", self.softness_depth, 1e-5, 0.1)
        check_range("SpongeContactParams.impedance_min", self.impedance_min, 1e-4, 0.9999)
        check_range("SpongeContactParams.impedance_max", self.impedance_max, self.impedance_min, 0.9999)
        check_range("SpongeContactParams.friction_timeconst", self.friction_timeconst, 1e-4, 1.0)


@dataclass(frozen=True)
class SceneParams:
    """Everything the MuJoCo plant is built from.

    ``timestep`` is the physics step: 1 ms, one physics step per 1 kHz control
    tick, with MuJoCo's ``implicitfast`` integrator so that the stiff
    velocity servos of the base and the table lift are integrated implicitly
    (stable at this step); the sponge contact's time constant is kept at
    least twice the step, as MuJoCo's soft-contact model requires.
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
        for name in ("timeconst", "friction_timeconst"):
            value = getattr(self.sponge, name)
            if value < 2.0 * self.timestep:
                raise ConfigError(f"SceneParams.sponge.{name}: {value} must be >= 2 * timestep = {2 * self.timestep}")
        if len(self.torque_limits) != 7 or any(t <= 0 for t in self.torque_limits):
            raise ConfigError(f"SceneParams.torque_limits: expected 7 positive values, got {self.torque_limits!r}")
        if len(self.arm_init) != 7:
            raise ConfigError(f"SceneParams.arm_init: expected 7 joint angles, got {self.arm_init!r}")
        check_range("SceneParams.table_height", self.table_height, 0.4, 1.1)
