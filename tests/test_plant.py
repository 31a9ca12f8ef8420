"""The MuJoCo plant: table lift, contact force readout, sponge friction and stick-slip."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from vicbench.closed_loop import ClosedLoop
from vicbench.errors import ConfigError
from vicbench.robot.scene_params import SceneParams, SpongeContactParams


def test_physics_step_is_the_control_period():
    loop = ClosedLoop()
    assert loop.plant.model.opt.timestep == pytest.approx(0.001)
    assert loop.plant.model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    with pytest.raises(ConfigError, match="friction_timeconst"):
        SceneParams(sponge=SpongeContactParams(friction_timeconst=0.0015))


def test_table_lift_follows_its_target():
    loop = ClosedLoop()
    h0 = loop.plant.table_height
    x0, r0 = loop.tcp_pose()
    loop.plant.set_table_lift(0.1)
    for _ in range(1500):
        loop.tick(x0, r0, np.full(3, 500.0))
    assert loop.plant.table_height == pytest.approx(h0 + 0.1, abs=1e-3)


def _slide(k: float, duration: int = 3000) -> tuple[np.ndarray, np.ndarray]:
    """Press 5 cm into the table with stiffness k, then drag x_d along -x at 0.1 m/s."""
    loop = ClosedLoop()
    x0, r0 = loop.tcp_pose()
    kk = np.full(3, k)
    x_d = np.array([x0[0] + 0.15, x0[1], loop.plant.table_height - 0.05])
    for _ in range(1500):
        loop.tick(x_d, r0, kk)
    forces, slip = np.empty((duration, 3)), np.empty(duration)
    skin = loop.plant.model.body("sponge_skin").id
    buf = np.zeros(6)
    for i in range(duration):
        x_d = x_d + np.array([-1e-4, 0.0, 0.0])
        loop.tick(x_d, r0, kk)
        forces[i] = loop.plant.contact_force()
        mujoco.mj_objectVelocity(loop.plant.model, loop.plant.data, mujoco.mjtObj.mjOBJ_BODY, skin, buf, 0)
        slip[i] = buf[3]
    return forces[1000:], slip[1000:]


def test_contact_force_sign_and_friction_direction():
    forces, slip = _slide(500.0, 1500)
    assert np.all(forces[:, 2] > 5.0), "pressing down: the table pushes the sponge up (+z)"
    # Dragging along -x: friction on the sponge points +x, bounded by mu_static * F_z.
    mu = SpongeContactParams().mu_static
    assert np.mean(forces[:, 0]) > 0
    assert np.all(np.abs(forces[:, 0]) <= mu * forces[:, 2] * 1.02 + 0.1)
    assert np.mean(slip) < 0


def test_pressing_hard_while_sliding_shows_stick_slip():
    """HS (k = 1000) presses ~4x harder than LS (k = 200): it sticks and slips, LS slides smoothly."""
    f_hs, slip_hs = _slide(1000.0)
    f_ls, slip_ls = _slide(200.0)
    assert f_hs[:, 2].mean() > 3 * f_ls[:, 2].mean()
    stuck = np.abs(slip_hs) < 0.02
    sticks = np.count_nonzero(np.diff(stuck.astype(int)) == 1)
    assert sticks >= 10, f"only {sticks} stick phases in 2 s"
    assert 0.2 < stuck.mean() < 0.95
    assert f_hs[:, 0].std() > 5.0 * f_ls[:, 0].std(), (f_hs[:, 0].std(), f_ls[:, 0].std())
    # LS slides smoothly.
    assert (np.abs(slip_ls) < 0.02).mean() < 0.1


def test_contact_force_readout_equals_mujocos_contact_force():
    """The vectorised readout against MuJoCo's own mj_contactForce, contact by contact."""
    loop = ClosedLoop()
    x0, r0 = loop.tcp_pose()
    x_d = np.array([x0[0] + 0.05, x0[1], loop.plant.table_height - 0.05])
    for _ in range(1500):
        loop.tick(x_d, r0, np.full(3, 800.0))
    m, d = loop.plant.model, loop.plant.data
    assert d.ncon >= 1
    expected = np.zeros(3)
    buf = np.zeros(6)
    sponge = m.geom("sponge_pad").id
    for i in range(d.ncon):
        mujoco.mj_contactForce(m, d, i, buf)
        f = d.contact[i].frame.reshape(3, 3).T @ buf[:3]  # on geom2, world frame
        expected += f if d.contact[i].geom2 == sponge else -f
    np.testing.assert_allclose(loop.plant.contact_force(), expected, rtol=1e-12, atol=1e-12)


def test_plant_parameters_are_validated_with_the_field_name():
    from vicbench.robot.description import BaseParams, ToolParams

    with pytest.raises(ConfigError, match=r"ToolParams\.pad_size"):
        ToolParams(pad_size=(0.1, 0.1))
    with pytest.raises(ConfigError, match=r"ToolParams\.holder_mass"):
        ToolParams(holder_mass=-1.0)
    with pytest.raises(ConfigError, match=r"BaseParams\.half_size"):
        BaseParams(half_size=(0.4, 0.0, 0.2))
    with pytest.raises(ConfigError, match=r"SceneParams\.timestep"):
        SceneParams(timestep=0.01)
    with pytest.raises(ConfigError, match=r"SpongeContactParams\.mu_static"):
        SpongeContactParams(mu_static=0.1, mu_kinetic=0.5)
