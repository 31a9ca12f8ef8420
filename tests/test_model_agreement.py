"""Pinocchio (the controller's model) against MuJoCo (the plant): same robot, same numbers."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from helpers import assert_close

from vicbench.robot.description import ARM_JOINTS, FLANGE_LINK, TCP_LINK, moca_arm_urdf
from vicbench.robot.mujoco_model import FLANGE_SITE, TCP_SITE, build_moca_model
from vicbench.robot.pinocchio_model import build_pinocchio_model

N_CONFIGS = 25


@pytest.fixture(scope="module")
def models():
    m = build_moca_model()
    return m, mujoco.MjData(m), build_pinocchio_model()


def _random_state(m: mujoco.MjModel, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    q = np.zeros(10)
    q[:2] = rng.uniform(-2.0, 2.0, 2)
    q[2] = rng.uniform(-np.pi, np.pi)
    for i, name in enumerate(ARM_JOINTS):
        lo, hi = m.jnt_range[m.joint(name).id]
        q[3 + i] = rng.uniform(lo, hi)
    v = rng.normal(0.0, 1.0, 10)
    return q, v


def _set(m, d, q, v):
    mujoco.mj_resetData(m, d)
    d.qpos[:10] = q
    d.qvel[:10] = v
    mujoco.mj_forward(m, d)


def test_urdf_has_no_gripper_and_has_the_tool():
    urdf = moca_arm_urdf()
    assert "panda_leftfinger" not in urdf and "panda_hand" not in urdf
    assert TCP_LINK in urdf and "sponge_pad" in urdf
    assert "package://" not in urdf and ".dae" not in urdf


def test_dimensions_and_limits(models):
    m, _, pm = models
    assert pm.nq == pm.nv == 10
    names = [pm.names[i] for i in range(1, pm.njoints)]
    assert names == ["base_x", "base_y", "base_yaw", *ARM_JOINTS]
    limits = [m.actuator_ctrlrange[m.actuator(f"{j}_motor").id][1] for j in ARM_JOINTS]
    assert limits == [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]
    assert_close(pm.lowerPositionLimit[3:], m.jnt_range[3:10, 0], rtol=0, atol=1e-12, what="lower limits")


def test_inertia_bias_and_jacobians_agree(models, rng):
    """M(q), C(q, v) v + g(q) and the flange/TCP Jacobians at random states, to 1e-6 relative."""
    m, d, pm = models
    pd = pm.createData()
    worst = {"M": 0.0, "bias": 0.0, "gravity": 0.0, "J": 0.0}
    for _ in range(N_CONFIGS):
        q, v = _random_state(m, rng)
        _set(m, d, q, v)
        m_mj = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, m_mj)  # MuJoCo >= 4 signature
        m_pin = pin.crba(pm, pd, q)
        m_pin = np.triu(m_pin) + np.triu(m_pin, 1).T
        assert_close(m_mj[:10, :10], m_pin, rtol=1e-6, what="M(q)")
        bias = pin.rnea(pm, pd, q, v, np.zeros(10))
        assert_close(d.qfrc_bias[:10], bias, rtol=1e-6, what="C(q,v)v + g(q)")
        grav = pin.computeGeneralizedGravity(pm, pd, q)
        _set(m, d, q, np.zeros(10))
        assert_close(d.qfrc_bias[:10], grav, rtol=1e-6, what="g(q)")
        pin.computeJointJacobians(pm, pd, q)
        pin.updateFramePlacements(pm, pd)
        for site, frame in ((TCP_SITE, TCP_LINK), (FLANGE_SITE, FLANGE_LINK)):
            sid = m.site(site).id
            jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
            mujoco.mj_jacSite(m, d, jp, jr, sid)
            j_pin = pin.getFrameJacobian(pm, pd, pm.getFrameId(frame), pin.LOCAL_WORLD_ALIGNED)
            assert_close(np.vstack([jp, jr])[:, :10], j_pin, rtol=1e-6, what=f"J at {site}")
            assert_close(d.site_xpos[sid], pd.oMf[pm.getFrameId(frame)].translation, rtol=0, atol=1e-9, what=site)
            assert_close(
                d.site_xmat[sid].reshape(3, 3), pd.oMf[pm.getFrameId(frame)].rotation, rtol=0, atol=1e-9, what=site
            )
        worst["M"] = max(worst["M"], float(np.abs(m_mj[:10, :10] - m_pin).max() / np.abs(m_pin).max()))
    # The 1e-6 requirement is loose: the two sides agree to rounding error.
    assert worst["M"] < 1e-12


def test_arm_block_is_fixed_base_arm_inertia(models, rng):
    """Eq. (1) uses M_a(q_a): the arm block of the whole-body M does not depend on the base state."""
    _, _, pm = models
    pd = pm.createData()
    q, _ = _random_state(build_moca_model(), rng)
    m1 = pin.crba(pm, pd, q)[3:, 3:].copy()
    q2 = q.copy()
    q2[:3] = [1.3, -0.7, 2.1]
    m2 = pin.crba(pm, pd, q2)[3:, 3:]
    assert_close(m1, m2, rtol=1e-14, what="M_a independent of the base pose")
