"""The controller's model of MOCA in Pinocchio.

A 10-DoF kinematic tree: the planar base (prismatic x, prismatic y, revolute
yaw; the platform's inertia sits on the yaw joint) carrying the arm parsed
from the same URDF string MuJoCo parses
(:func:`vicbench.robot.description.moca_arm_urdf`), mounted at
:attr:`BaseParams.arm_mount`. Configuration and velocity share the MuJoCo
ordering ``[base_x, base_y, base_yaw, panda_joint1..7]`` (nq = nv = 10).
"""

from __future__ import annotations

import functools

import numpy as np
import pinocchio as pin

from vicbench.robot.description import BASE_JOINTS, TCP_LINK, BaseParams, ToolParams, moca_arm_urdf


def build_pinocchio_model(base: BaseParams | None = None, tool: ToolParams | None = None) -> pin.Model:
    """Build the 10-DoF whole-body model (base + arm + tool): a new model, built once per process."""
    return pin.Model(_built(base or BaseParams(), tool or ToolParams()))


@functools.lru_cache(maxsize=8)
def _built(base: BaseParams, tool: ToolParams) -> pin.Model:
    model = pin.Model()
    model.name = "moca"
    eye = pin.SE3.Identity()
    jx = model.addJoint(0, pin.JointModelPX(), eye, BASE_JOINTS[0])
    jy = model.addJoint(jx, pin.JointModelPY(), eye, BASE_JOINTS[1])
    jyaw = model.addJoint(jy, pin.JointModelRZ(), eye, BASE_JOINTS[2])
    com = np.array([0.0, 0.0, base.com_height])
    model.appendBodyToJoint(jyaw, pin.Inertia(base.mass, com, np.diag(base.inertia_diag)), eye)
    joint_frame = model.addJointFrame(jyaw, -1)
    body_frame = model.addBodyFrame("base", jyaw, eye, joint_frame)
    mount = pin.SE3(np.eye(3), np.array(base.arm_mount, dtype=float))
    mount_frame = model.addFrame(pin.Frame("arm_mount", jyaw, body_frame, mount, pin.FrameType.OP_FRAME))
    arm = pin.buildModelFromXML(moca_arm_urdf(tool))
    full = pin.appendModel(model, arm, mount_frame, eye)
    if full.nq != 10 or full.nv != 10:  # pragma: no cover - URDF layout change
        raise RuntimeError(f"expected a 10-DoF model, got nq={full.nq} nv={full.nv}")
    if not full.existFrame(TCP_LINK):  # pragma: no cover
        raise RuntimeError(f"frame {TCP_LINK!r} missing from the Pinocchio model")
    return full
