"""The model terms the compiled 1 kHz path reads: one set of arrays, at most one evaluation per state.

:func:`vicbench.kernels.rigid_body.rigid_body_terms` fills M, ``C qd + g``, g, the world-frame joint
Jacobians, the TCP parent joint's placement and ``C^T qd`` (what the momentum observer needs of the Coriolis
matrix) from the Pinocchio model's joints and inertias, in one pass; Pinocchio's ``computeAllTerms`` and
``computeCoriolisMatrix`` are its oracle (``tests/test_rigid_body.py``: equal to 1e-12). The arrays are
the same objects for the views' lifetime and change in place, so the kernels read them with no copy, and a
compiled loop can evaluate the next state itself (:meth:`kernel_args`). The TCP pose and Jacobian are
derived inside the kernels (:mod:`vicbench.kernels.kinematics`).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from vicbench.errors import ConfigError
from vicbench.kernels.tiers import kernels
from vicbench.robot.description import TCP_LINK

rb = kernels("rigid_body")


def rigid_body_model(model: pin.Model) -> tuple[np.ndarray, ...]:
    """The model arrays of :func:`~vicbench.kernels.rigid_body.rigid_body_terms` from a Pinocchio model of
    1-DoF prismatic/revolute joints along a local axis (``PX`` .. ``RZ``, or unaligned) and its gravity."""
    n = model.nv
    if model.nq != n or model.njoints != n + 1:
        raise ConfigError(f"rigid_body_model: only 1-DoF joints are supported (nq {model.nq}, nv {n})")
    if n > rb.MAX_JOINTS:
        raise ConfigError(f"rigid_body_model: at most {rb.MAX_JOINTS} joints are supported, the model has {n}")
    jtype = np.empty(n, dtype=np.int64)
    axis = np.zeros((n, 3))
    parent = np.empty(n, dtype=np.int64)
    rot, pos = np.empty((n, 3, 3)), np.empty((n, 3))
    mass, lever, inertia = np.empty(n), np.empty((n, 3)), np.empty((n, 3, 3))
    for i in range(1, model.njoints):
        k, joint = i - 1, model.joints[i]
        name = joint.shortname()
        kinds = {"P": rb.PRISMATIC, "R": rb.REVOLUTE}
        if name[-2:-1] in "PR" and name[-1] in "XYZ" and name.startswith("JointModel") and len(name) == 12:
            jtype[k], axis[k, "XYZ".index(name[-1])] = kinds[name[-2]], 1.0
        elif name in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
            jtype[k] = rb.REVOLUTE if "Revolute" in name else rb.PRISMATIC
            axis[k] = joint.extract().axis
        else:
            raise ConfigError(f"rigid_body_model: joint {model.names[i]!r} is a {name}, not a 1-DoF axis joint")
        parent[k] = model.parents[i] - 1
        rot[k], pos[k] = model.jointPlacements[i].rotation, model.jointPlacements[i].translation
        y = model.inertias[i]
        mass[k], lever[k], inertia[k] = y.mass, y.lever, y.inertia
    return jtype, axis, parent, rot, pos, mass, lever, inertia, np.array(model.gravity.linear)


class ModelViews:
    """The model terms the controller and the observer share, as arrays the kernels read."""

    def __init__(self, model: pin.Model, frame: str = TCP_LINK) -> None:
        self.model = model
        frame_id = model.getFrameId(frame)
        f = model.frames[frame_id]
        self.frame_id = frame_id
        self.parent_joint = f.parentJoint
        self.frame_placement = np.concatenate([f.placement.rotation.reshape(-1), f.placement.translation])
        """(12,) the frame's rotation (row-major) and translation on its parent joint."""
        n = model.nv
        self._model_arrays = rigid_body_model(model)
        self.joint_rotations = np.zeros((n, 3, 3))
        """(n, 3, 3) every joint frame's rotation in the world."""
        self.joint_translations = np.zeros((n, 3))
        self.joint_jacobians = np.zeros((6, n))
        """(6, n) the joint Jacobians, world frame (Pinocchio's ``data.J``)."""
        self.mass_matrix = np.zeros((n, n))
        self.bias = np.zeros(n)
        """C(q, qd) qd + g(q)."""
        self.gravity = np.zeros(n)
        self.coriolis_t_qd = np.zeros(n)
        """C(q, qd)^T qd for Pinocchio's C (dM/dt = C + C^T): the gradient of the kinetic energy."""
        self.joint_rotation = self.joint_rotations[self.parent_joint - 1]
        """(3, 3) a view: the TCP parent joint's rotation in the world."""
        self.joint_translation = self.joint_translations[self.parent_joint - 1]
        self._at = b""

    def kernel_args(self) -> tuple[np.ndarray, ...]:
        """The arguments of :func:`~vicbench.kernels.rigid_body.rigid_body_terms` after (q, qd): the results,
        written in place into this object's arrays (a compiled loop evaluates the next state with them)."""
        return (
            self.joint_rotations, self.joint_translations, self.joint_jacobians, self.mass_matrix, self.bias,
            self.gravity, self.coriolis_t_qd,
        )  # fmt: skip

    def model_args(self) -> tuple[np.ndarray, ...]:
        """The model arrays of :func:`~vicbench.kernels.rigid_body.rigid_body_terms` (before q, qd)."""
        return self._model_arrays

    def invalidate(self) -> None:
        """Forget the evaluated state (the next :meth:`evaluate` recomputes)."""
        self._at = b""

    def evaluate(self, q: np.ndarray, v: np.ndarray) -> None:
        """All the terms at (q, v) (10,), unless that is the state evaluated last."""
        key = q.tobytes() + v.tobytes()
        if key != self._at:
            rb.rigid_body_terms(*self._model_arrays, q, v, *self.kernel_args())
            self._at = key

    def evaluate_new_state(self, q: np.ndarray, v: np.ndarray) -> None:
        """The terms at a state known to be new (right after a physics step), without the cache check.

        The cache then holds no key: the next :meth:`evaluate` by anyone recomputes (safe, not free); a
        loop that knows the state has not changed since (the environment) skips that call.
        """
        rb.rigid_body_terms(*self._model_arrays, q, v, *self.kernel_args())
        self._at = b""
