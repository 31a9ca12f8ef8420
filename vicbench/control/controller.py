"""MOCA's weighted whole-body Cartesian impedance controller (paper sec. II-A).

One :meth:`WholeBodyImpedanceController.compute` call is one 1 kHz tick:

1. Model terms at (q, qd): M, C qd + g, g, the joint placements and Jacobians
   (one compiled rigid-body pass on the Pinocchio model, Pinocchio its oracle,
   shared with the momentum observer through
   :class:`~vicbench.control.model_views.ModelViews`).
2. The controller's whole-body inertia is eq. (1)'s block diagonal
   ``M = diag(M_v, M_a(q_a))``: virtual mass on the base, the real arm.
3. Impedance wrench (eq. 5 with the signs of docs/design.md sec. 1): ``F = -K e - D xd`` with
   ``e = [x - x_d; log(R R_d^T)]``, K = diag(k_x, k_y, k_z, k_r, k_r, k_r) (k
   given per tick, k_r constant) and D by double diagonalisation with the
   Cartesian inertia.
4. Secondary task ``tau0 = -D0 qd - K0 (q - q0)``, resolved with F through
   eq. (4) (corrected null space).
5. Arm: ``tau_a + C_a qd + g_a``, saturated at the torque limits (reported).
   Base: ``tau_m`` drives the virtual mass-damper into a velocity command.

Steps 2-5 run as one compiled kernel (:func:`vicbench.kernels.impedance.impedance_tick`);
:class:`~vicbench.control.numpy_impedance.NumpyImpedanceController` is the
same controller in NumPy/LAPACK, kept as the kernel's test oracle.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from vicbench.control.damping import double_diagonalization_damping
from vicbench.control.model_views import ModelViews
from vicbench.control.modes import ModeParams, MotionMode
from vicbench.control.output import ControlOutput
from vicbench.control.params import ControllerParams
from vicbench.control.virtual_base import VirtualBase
from vicbench.kernels.tiers import kernels
from vicbench.robot.model_terms import WholeBodyTerms

kern = kernels("impedance")

__all__ = ["ControlOutput", "WholeBodyImpedanceController"]

_FAILURES = {
    kern.ARM_INERTIA_NOT_PD: "arm inertia is not positive definite",
    kern.WEIGHTED_INERTIA_SINGULAR: "weighted Cartesian inertia is singular",
    kern.DAMPING_NOT_PD: "double diagonalisation: C is not positive definite",
}
_NO_CTRL = np.zeros(0)
_NO_ACT = np.zeros(0, dtype=np.int64)


def _mode_vectors(mode: ModeParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    h = np.concatenate([np.full(3, mode.h_base), np.full(7, mode.h_arm)])
    return h, np.full(10, mode.k0), np.full(10, mode.d0)


class WholeBodyImpedanceController:
    """Weighted whole-body Cartesian impedance control of the 10-DoF MOCA."""

    def __init__(self, model: pin.Model, params: ControllerParams | None = None) -> None:
        self.params = params or ControllerParams()
        p = self.params
        self.terms = WholeBodyTerms(model)
        """Cached model terms for callers (TCP pose, damping queries); the tick itself reads :attr:`views`."""
        self.views = ModelViews(model)
        self.base = VirtualBase(np.array(p.base_mass), np.array(p.base_damping), np.array(p.base_velocity_limit))
        self._base_mass_inv = 1.0 / np.array(p.base_mass)  # M_v^-1 (diagonal)
        self._tau_limit = np.array(p.torque_limits)
        self._rot_k = np.full(3, p.rot_stiffness)
        self._stiffness = np.empty(6)
        self._mode_table = {MotionMode.MANIPULATION: p.manipulation, MotionMode.LOCOMOTION: p.locomotion}
        self.mode = MotionMode.MANIPULATION
        self._gains = np.zeros(kern.G_SIZE)
        self._set_gains(*_mode_vectors(p.manipulation))
        self._blend_from = (self._h, self._k0, self._d0)
        self._blend_to = self._blend_from
        self._blend_left = 0
        self._blend_steps = max(1, round(p.mode_blend_time / p.dt))
        self.saturation_count = 0
        self._par = self._kernel_params()
        self._out = np.zeros(kern.O_SIZE)
        self._k3 = np.empty(3)

    def _kernel_params(self) -> np.ndarray:
        p = self.params
        par = np.zeros(kern.P_SIZE)
        par[kern.P_ROT_K] = p.rot_stiffness
        par[kern.P_ZETA] = p.damping_ratio
        par[kern.P_COMPENSATE_C] = 1.0 if p.compensate_coriolis else 0.0
        par[kern.P_BASE_MASS_INV : kern.P_BASE_MASS_INV + 3] = self._base_mass_inv
        mass, damping = np.array(p.base_mass, dtype=float), np.array(p.base_damping, dtype=float)
        den = mass + p.dt * damping  # the virtual base's semi-implicit update (VirtualBase.step)
        par[kern.P_BASE_A : kern.P_BASE_A + 3] = mass / den
        par[kern.P_BASE_B : kern.P_BASE_B + 3] = p.dt / den
        par[kern.P_BASE_VEL_LIMIT : kern.P_BASE_VEL_LIMIT + 3] = p.base_velocity_limit
        par[kern.P_TAU_LIMIT : kern.P_TAU_LIMIT + 7] = self._tau_limit
        par[kern.P_FRAME : kern.P_FRAME + 12] = self.views.frame_placement
        return par

    # -- state ---------------------------------------------------------------
    def _set_gains(self, h: np.ndarray, k0: np.ndarray, d0: np.ndarray) -> None:
        self._h, self._k0, self._d0 = h, k0, d0
        self._sigma = 1.0 / (h * h)
        g = self._gains
        g[kern.G_SIGMA : kern.G_SIGMA + 10] = self._sigma
        g[kern.G_K0 : kern.G_K0 + 10] = k0
        g[kern.G_D0 : kern.G_D0 + 10] = d0

    @property
    def q0(self) -> np.ndarray:
        """(10,) rest configuration of the secondary task (a copy; assign to change it)."""
        return self._gains[kern.G_Q0 : kern.G_Q0 + 10].copy()

    @q0.setter
    def q0(self, value: np.ndarray) -> None:
        self._gains[kern.G_Q0 : kern.G_Q0 + 10] = np.asarray(value, dtype=float)

    def reset(self, q: np.ndarray, mode: MotionMode = MotionMode.MANIPULATION) -> None:
        """Start from configuration ``q`` (10,) at rest in ``mode``; q0 = q."""
        self.mode = MotionMode(mode)
        self._set_gains(*_mode_vectors(self._mode_table[self.mode]))
        self._blend_left = 0
        self.q0 = q
        self.base.reset()
        self.saturation_count = 0
        self.views.invalidate()

    def set_mode(self, mode: MotionMode, q: np.ndarray) -> None:
        """Switch motion mode at configuration ``q``: q0 <- q, H, K0, D0 blend to the new mode's."""
        mode = MotionMode(mode)
        self.q0 = q
        if mode == self.mode:
            return
        self.mode = mode
        self._blend_from = (self._h, self._k0, self._d0)
        self._blend_to = _mode_vectors(self._mode_table[mode])
        self._blend_left = self._blend_steps

    def advance_blend(self) -> None:
        """One tick of the mode blend (H, K0, D0 move 1/N of the way after :meth:`set_mode`); a no-op otherwise.

        :meth:`compute` calls it; a loop that runs the kernel itself (the environment) calls it once per tick.
        """
        if self._blend_left <= 0:
            return
        self._blend_left -= 1
        a = 1.0 - self._blend_left / self._blend_steps
        (h0, k0, d0), (h1, k1, d1) = self._blend_from, self._blend_to
        self._set_gains((1 - a) * h0 + a * h1, (1 - a) * k0 + a * k1, (1 - a) * d0 + a * d1)

    @property
    def blending(self) -> bool:
        """Whether a mode blend is under way (:meth:`advance_blend` changes the gains at the next tick)."""
        return self._blend_left > 0

    @property
    def weights(self) -> np.ndarray:
        """Current diagonal of H (10,)."""
        return self._h.copy()

    # -- one tick ------------------------------------------------------------
    def compute(
        self, q: np.ndarray, qd: np.ndarray, x_d: np.ndarray, rot_d: np.ndarray, stiffness: np.ndarray
    ) -> ControlOutput:
        """One control tick.

        Args:
            q, qd: (10,) measured configuration and velocity (base x, y, yaw, arm 1-7).
            x_d: (3,) desired TCP position (equilibrium of the spring), m.
            rot_d: (3, 3) desired TCP orientation.
            stiffness: (3,) translational stiffness k, N/m.
        """
        q = np.ascontiguousarray(q, dtype=np.float64)
        qd = np.ascontiguousarray(qd, dtype=np.float64)
        return ControlOutput.snapshot(self.compute_into(q, qd, x_d, rot_d, stiffness))

    def compute_into(
        self,
        q: np.ndarray,
        qd: np.ndarray,
        x_d: np.ndarray,
        rot_d: np.ndarray,
        stiffness: np.ndarray,
        ctrl: np.ndarray = _NO_CTRL,
        act: np.ndarray = _NO_ACT,
    ) -> np.ndarray:
        """:meth:`compute` into the controller's output buffer (layout ``kernels.impedance.O_*``), returned.

        The buffer is overwritten by the next tick. ``q``, ``qd``: contiguous float64 (10,) arrays;
        ``ctrl``/``act``: write the arm torques and base velocities straight into ``ctrl[act]``.
        """
        self.advance_blend()
        views = self.views
        views.evaluate(q, qd)
        k3 = self._k3
        k3[:] = stiffness
        status = kern.impedance_tick(
            views.mass_matrix,
            views.bias,
            views.gravity,
            views.joint_jacobians,
            views.joint_rotation,
            views.joint_translation,
            q,
            qd,
            np.asarray(x_d, dtype=np.float64),
            np.asarray(rot_d, dtype=np.float64),
            k3,
            self._par,
            self._gains,
            self.base.velocity,
            self._out,
            ctrl,
            act,
        )
        if status != kern.OK:
            self.raise_failure(status)
        if self._out[kern.O_ANY_SATURATED] != 0.0:
            self.saturation_count += 1
        return self._out

    def kernel_args(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The arrays :func:`~vicbench.kernels.impedance.impedance_tick` reads and writes, in its order: the
        parameters (``P_*``), the gains (``G_*``, changed in place by the mode blend), the virtual base's
        velocity and the output buffer (``O_*``). The parameters, gains and output buffer are the same objects for
        the controller's lifetime; the base's velocity array is replaced by :meth:`VirtualBase.reset` and
        :meth:`VirtualBase.step`, so call this again after a reset (the environment does, in ``reset``)."""
        return self._par, self._gains, self.base.velocity, self._out

    def last_output(self) -> ControlOutput:
        """A snapshot of the last tick's output (whichever loop ran it: :meth:`compute`, a closed loop, an env)."""
        return ControlOutput.snapshot(self._out)

    @staticmethod
    def raise_failure(status: int) -> None:
        """Raise the error a kernel status code stands for."""
        raise np.linalg.LinAlgError(_FAILURES.get(status, f"impedance kernel failed (status {status})"))

    def damping_matrix(self, q: np.ndarray, qd: np.ndarray, stiffness: np.ndarray) -> np.ndarray:
        """The (6, 6) damping D the controller would apply at (q, qd) with translational ``stiffness``.

        No side effect on the controller's state (the model evaluation is cached per state).
        """
        t = self.terms
        t.update(q, qd)
        j_b, j_a = t.jacobian[:, :3], t.jacobian[:, 3:]
        _, x_a, info = lapack.dposv(t.arm_inertia, j_a.T)
        if info != 0:
            raise np.linalg.LinAlgError(f"arm inertia is not positive definite (LAPACK info={info})")
        jb_minv = j_b * self._base_mass_inv
        g_a, g_b = j_a @ x_a, jb_minv @ j_b.T
        k = np.concatenate([np.asarray(stiffness, dtype=float), self._rot_k])
        return double_diagonalization_damping(g_b + g_a, k, self.params.damping_ratio)
