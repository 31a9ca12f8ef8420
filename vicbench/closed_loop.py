"""MOCA under whole-body impedance control: plant and controller in one 1 kHz loop.

:class:`ClosedLoop` is what the teacher, the environments and the tests drive:
each :meth:`ClosedLoop.tick` reads the plant, runs the controller once and
steps the physics once (control period = physics step = 1 ms).
"""

from __future__ import annotations

import numpy as np

from vicbench.control.controller import ControlOutput, WholeBodyImpedanceController
from vicbench.control.modes import MotionMode
from vicbench.control.params import ControllerParams
from vicbench.errors import ConfigError
from vicbench.robot.pinocchio_model import build_pinocchio_model
from vicbench.robot.plant import MocaPlant
from vicbench.robot.scene_params import SceneParams


class ClosedLoop:
    """The simulated MOCA and its controller, ticking together."""

    def __init__(self, scene: SceneParams | None = None, controller: ControllerParams | None = None) -> None:
        self.plant = MocaPlant(scene)
        controller = controller or ControllerParams(torque_limits=self.plant.params.torque_limits)
        if abs(controller.dt - self.plant.params.timestep) > 1e-12:
            raise ConfigError(
                f"ControllerParams.dt: {controller.dt} must equal the physics step {self.plant.params.timestep} "
                "(one physics step per control tick)"
            )
        model = build_pinocchio_model(self.plant.params.base, self.plant.params.tool)
        self.controller = WholeBodyImpedanceController(model, controller)
        self.last: ControlOutput | None = None
        self.reset()

    def reset(
        self,
        arm_q: np.ndarray | None = None,
        base_pose: np.ndarray | None = None,
        mode: MotionMode = MotionMode.MANIPULATION,
        friction_scale: float = 1.0,
        table_offset: float = 0.0,
    ) -> None:
        """Robot at rest in ``arm_q`` on ``base_pose``; controller reset (q0 = q)."""
        self.plant.reset(arm_q, base_pose, friction_scale, table_offset)
        self.controller.reset(self.plant.q, mode)
        self.last = None

    def tcp_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Current TCP position (3,) and orientation (3, 3), from the controller's model."""
        terms = self.controller.terms
        terms.update(self.plant.q, self.plant.qd)
        return terms.position.copy(), terms.rotation.copy()

    def set_mode(self, mode: MotionMode) -> None:
        """Switch locomotion/manipulation at the current configuration."""
        self.controller.set_mode(mode, self.plant.q)

    def tick(self, x_d: np.ndarray, rot_d: np.ndarray, stiffness: np.ndarray) -> ControlOutput:
        """One control tick and one physics step."""
        plant = self.plant
        out = self.controller.compute(plant.q, plant.qd, x_d, rot_d, stiffness)
        plant.set_arm_torque(out.arm_torque)
        plant.set_base_velocity(out.base_velocity)
        plant.step()
        self.last = out
        return out
