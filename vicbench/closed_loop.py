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
from vicbench.robot.description import ARM_JOINTS, BASE_JOINTS
from vicbench.robot.pinocchio_model import build_pinocchio_model
from vicbench.robot.plant import MocaPlant
from vicbench.robot.scene_params import SceneParams


class ClosedLoop:
    """The simulated MOCA and its controller, ticking together."""

    def __init__(
        self,
        scene: SceneParams | None = None,
        controller: ControllerParams | None = None,
        controller_class: type[WholeBodyImpedanceController] = WholeBodyImpedanceController,
    ) -> None:
        """``controller_class``: the compiled controller (default) or its NumPy oracle
        (:class:`~vicbench.control.numpy_impedance.NumpyImpedanceController`)."""
        self.plant = MocaPlant(scene)
        controller = controller or ControllerParams(torque_limits=self.plant.params.torque_limits)
        if abs(controller.dt - self.plant.params.timestep) > 1e-12:
            raise ConfigError(
                f"ControllerParams.dt: {controller.dt} must equal the physics step {self.plant.params.timestep} "
                "(one physics step per control tick)"
            )
        model = build_pinocchio_model(self.plant.params.base, self.plant.params.tool)
        self.controller = controller_class(model, controller)
        self.last: ControlOutput | None = None
        m, d = self.plant.model, self.plant.data
        # Views of MuJoCo's state and the actuator indices (arm motors, then base velocity servos): the
        # controller reads q, qd and writes its commands in place.
        self._q = d.qpos[:10]
        self._qd = d.qvel[:10]
        self._ctrl = d.ctrl
        self._act = np.array(
            [m.actuator(f"{j}_motor").id for j in ARM_JOINTS] + [m.actuator(f"{j}_vel").id for j in BASE_JOINTS],
            dtype=np.int64,
        )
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

    def kernel_args(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """What a compiled loop reads and writes in MuJoCo: q (10,), qd (10,) (views of ``qpos``/``qvel``),
        ``ctrl`` and the actuator indices (7 arm motors, then 3 base velocity servos) the controller writes to."""
        return self._q, self._qd, self._ctrl, self._act

    def tcp_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Current TCP position (3,) and orientation (3, 3), from the controller's model."""
        terms = self.controller.terms
        terms.update(self.plant.q, self.plant.qd)
        return terms.position.copy(), terms.rotation.copy()

    def set_mode(self, mode: MotionMode) -> None:
        """Switch locomotion/manipulation at the current configuration."""
        self.controller.set_mode(mode, self.plant.q)

    def tick(self, x_d: np.ndarray, rot_d: np.ndarray, stiffness: np.ndarray) -> ControlOutput:
        """One control tick and one physics step; returns the tick's commands (a snapshot that stays valid)."""
        out = ControlOutput.snapshot(self.tick_into(x_d, rot_d, stiffness))
        self.last = out
        return out

    def tick_into(self, x_d: np.ndarray, rot_d: np.ndarray, stiffness: np.ndarray) -> np.ndarray:
        """:meth:`tick` returning the controller's output buffer (overwritten by the next tick; no snapshot).

        Leaves :attr:`last` untouched: the 1 kHz loops of the environments use this.
        """
        out = self.controller.compute_into(self._q, self._qd, x_d, rot_d, stiffness, self._ctrl, self._act)
        self.plant.step()
        return out
