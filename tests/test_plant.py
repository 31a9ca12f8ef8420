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


def _slide(k: float, duration: int = 3000, speed: float = 0.1, stribeck: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Press 5 cm into the table with stiffness k, then drag x_d along -x at ``speed`` m/s."""
    loop = ClosedLoop(SceneParams(stribeck_friction=stribeck))
    x0, r0 = loop.tcp_pose()
    kk = np.full(3, k)
    x_d = np.array([x0[0] + 0.3, x0[1], loop.plant.table_height - 0.05])  # the drag ends inside the table's edge
    for _ in range(1500):
        loop.tick(x_d, r0, kk)
    forces, slip = np.empty((duration, 3)), np.empty(duration)
    skin = loop.plant.model.body("sponge_skin").id
    buf = np.zeros(6)
    step = np.array([-speed * loop.plant.params.timestep, 0.0, 0.0])
    for i in range(duration):
        x_d = x_d + step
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


def _sticks(slip: np.ndarray, speed: float) -> tuple[int, float]:
    """Stick phases (the pad's speed falls below 20 % of the drag's and later rises again) and the stuck share."""
    stuck = np.abs(slip) < 0.2 * speed
    return int(np.count_nonzero(np.diff(stuck.astype(int)) == 1)), float(stuck.mean())


def test_velocity_weakening_friction_makes_a_compliant_drag_stick_and_slip():
    """Dragged at 5 cm/s on the compliant arm (k = 200 N/m), the pad sticks and slips: the Stribeck law's
    friction falls from mu_s at rest to mu_k sliding. The ablation, one change: a constant friction
    coefficient slides smoothly. HS (k = 1000) presses about 3x harder."""
    speed = 0.05
    f_weak, slip_weak = _slide(200.0, speed=speed)
    f_const, slip_const = _slide(200.0, speed=speed, stribeck=False)
    sticks, stuck = _sticks(slip_weak, speed)
    assert sticks >= 20, f"only {sticks} stick phases in 2 s"
    assert 0.2 < stuck < 0.95, stuck
    assert f_weak[:, 0].std() > 1.3 * f_const[:, 0].std(), (f_weak[:, 0].std(), f_const[:, 0].std())
    assert _sticks(slip_const, speed)[0] <= 2
    f_hs, _ = _slide(1000.0, speed=speed)
    assert f_hs[:, 2].mean() > 2.5 * f_weak[:, 2].mean()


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
    sponge = m.pair_geom1[m.pair("sponge_table").id]  # the layer's contact geometry
    assert m.geom(sponge).name == "sponge_contact"  # the default contact: one point at the face's centre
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


def _drive(loop: ClosedLoop, i: int, x0: np.ndarray) -> np.ndarray:
    """A scripted target: down into the table, a drag along -x (stick-slip at k = 1000), then lift off."""
    z = loop.plant.params.table_height
    if i < 1500:
        return np.array([x0[0] + 0.1, x0[1], z - 0.04])
    if i < 3000:
        return np.array([x0[0] + 0.1 - 1e-4 * (i - 1500), x0[1], z - 0.04])
    return np.array([x0[0] - 0.05, x0[1], z + 0.1])


@pytest.mark.parametrize(
    ("stribeck", "contact", "touchdown"),
    [(True, "face", "plastic"), (False, "face", "plastic"), (True, "face", "inertial"), (True, "corners", "plastic")],
)
def test_the_compiled_physics_step_is_the_bindings_step_bit_for_bit(stribeck, contact, touchdown):
    """``kernels.plant.physics_step`` (MuJoCo called from compiled code, the foam law and the Stribeck friction
    compiled) against :meth:`MocaPlant.step_bindings` (the bindings and the Python laws): press, drag with
    stick-slip, lift off, a table lift on the way; every state and every law value (the face-conforming torque
    in ``qfrc_applied`` among them) equal, every tick."""
    from vicbench.kernels import mujoco_api

    assert mujoco_api.AVAILABLE, f"no MuJoCo library for compiled code next to the bindings ({mujoco_api.LIBRARY})"
    scene = SceneParams(stribeck_friction=stribeck, sponge=SpongeContactParams(contact=contact, touchdown=touchdown))
    compiled, bindings = ClosedLoop(scene), ClosedLoop(scene)
    assert compiled.plant.kernel_step_args() is not None
    x0, r0 = compiled.tcp_pose()
    k = np.full(3, 1000.0)
    kinds = set()
    m = compiled.plant.model
    tilts = [m.jnt_dofadr[m.joint(name).id] for name in ("sponge_tilt_x", "sponge_tilt_y")]
    conform = 0.0
    landings, was_touching = 0, False
    for i in range(3600):
        x_d = _drive(compiled, i, x0)
        for loop in (compiled, bindings):
            loop.plant.set_table_lift(0.01 if 2000 <= i < 2300 else 0.0)
            loop.controller.compute_into(*loop.kernel_args()[:2], x_d, r0, k, *loop.kernel_args()[2:])
        compiled.plant.step()
        bindings.plant.step_bindings()
        a, b = compiled.plant, bindings.plant
        for name in ("qpos", "qvel", "qfrc_applied", "efc_force"):
            assert getattr(a.data, name).tobytes() == getattr(b.data, name).tobytes(), (i, name)
        assert a.foam.state.tobytes() == b.foam.state.tobytes(), i
        assert a.friction == b.friction, i
        assert a.landed == b.landed == (a.in_contact() and touchdown == "plastic" and contact == "face"), i
        landings += int(a.in_contact() and not was_touching)
        was_touching = a.in_contact()
        kinds.add((a.in_contact(), a.foam.force > 20.0))
        conform = max(conform, float(np.abs(a.data.qfrc_applied[tilts]).max()))
    assert kinds >= {(True, True), (False, False)}, kinds  # pressed hard, and free
    assert landings >= 1
    assert (conform > 1e-3) == (contact == "face"), conform  # the face-conforming torque acted (only there)
    if stribeck:
        assert a.friction != a.params.sponge.mu_static * a.friction_scale  # the law moved it


def test_the_plastic_touch_down_changes_the_landing_step_the_same_in_both_paths():
    """The plastic touch-down acts, and only where it should: stepped beside an inertial twin from the same
    start, the plastic plant (compiled and bindings alike, bit for bit) leaves the twin's trajectory on the step
    the layer first touches the table, not before; there the layer's face moves with the table, the twin's
    does not."""
    plastic = SceneParams(sponge=SpongeContactParams(touchdown="plastic"))
    inertial = SceneParams(sponge=SpongeContactParams(touchdown="inertial"))
    loops = [ClosedLoop(plastic), ClosedLoop(plastic), ClosedLoop(inertial)]
    x0, r0 = loops[0].tcp_pose()
    k = np.full(3, 1000.0)
    m = loops[0].plant.model
    face, surface = m.site("sponge_face").id, m.site("table_surface").id
    vel = np.zeros(6)
    for i in range(1500):
        x_d = _drive(loops[0], i, x0)
        for loop in loops:
            loop.controller.compute_into(*loop.kernel_args()[:2], x_d, r0, k, *loop.kernel_args()[2:])
        loops[0].plant.step()
        loops[1].plant.step_bindings()
        loops[2].plant.step()
        a, b, c = (loop.plant for loop in loops)
        assert a.data.qvel.tobytes() == b.data.qvel.tobytes(), i
        if a.in_contact():
            break
        assert a.data.qvel.tobytes() == c.data.qvel.tobytes(), i  # the same steps until the landing
    else:
        raise AssertionError("the pad never landed")
    assert a.data.qvel.tobytes() != c.data.qvel.tobytes()  # the landing step: the face's velocity was set

    def closing(plant) -> float:  # the face's approach to the table after the landing step, m/s
        mujoco.mj_objectVelocity(plant.model, plant.data, mujoco.mjtObj.mjOBJ_SITE, surface, vel, 0)
        table = float(vel[5])
        mujoco.mj_objectVelocity(plant.model, plant.data, mujoco.mjtObj.mjOBJ_SITE, face, vel, 0)
        return table - float(vel[5])

    for plant in (a, c):
        mujoco.mj_forward(plant.model, plant.data)
    assert abs(closing(a)) < 0.1 * abs(closing(c)), (closing(a), closing(c))


def test_mujoco_called_from_compiled_code_is_the_bindings_call():
    """``kernels.mujoco_api``: mj_step1/mj_step2/mj_objectVelocity by symbol, on the bindings' own structs."""
    import numba

    from vicbench.kernels import mujoco_api as api

    @numba.njit(cache=False)
    def run(model, data, n, body, buf):
        for _ in range(n):
            api.mj_step1(model, data)
            api.mj_object_velocity(model, data, api.OBJ_BODY, body, buf, 0)
            api.mj_step2(model, data)

    m = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><geom type="plane" size="1 1 .1"/>'
        '<body pos="0 0 .3"><freejoint/><geom size=".05"/></body></worldbody></mujoco>'
    )
    a, b = mujoco.MjData(m), mujoco.MjData(m)
    for d in (a, b):
        d.qvel[:3] = (0.4, -0.2, 0.0)
    buf, expected = np.zeros(6), np.zeros(6)
    run(m._address, a._address, 700, 1, buf)  # falls, bounces, rolls
    for _ in range(700):
        mujoco.mj_step1(m, b)
        mujoco.mj_objectVelocity(m, b, mujoco.mjtObj.mjOBJ_BODY, 1, expected, 0)
        mujoco.mj_step2(m, b)
    assert a.ncon > 0 and a.qpos.tobytes() == b.qpos.tobytes() and buf.tobytes() == expected.tobytes()


def test_the_edge_flag_fires_when_the_tipped_holder_bottoms_an_edge_the_same_in_both_paths():
    """The holder tipped 40 deg about its y and pressed onto the table: a corner of the undeformed face goes below
    the table by the densification cap, so ``FoamContact.edge`` and ``pad_limit`` fire; the compiled step and the
    bindings step agree bit for bit on every tick (the edge flag is part of the foam state compared)."""
    scene = SceneParams()
    compiled, bindings = ClosedLoop(scene), ClosedLoop(scene)
    x0, r0 = compiled.tcp_pose()
    a = np.radians(40.0)
    r_d = r0 @ np.array([[np.cos(a), 0.0, np.sin(a)], [0.0, 1.0, 0.0], [-np.sin(a), 0.0, np.cos(a)]])
    x_d = np.array([x0[0] + 0.1, x0[1], compiled.plant.params.table_height - 0.01])
    k = np.full(3, 1000.0)
    edges, limits = 0, 0
    for _ in range(2500):
        for loop in (compiled, bindings):
            loop.controller.compute_into(*loop.kernel_args()[:2], x_d, r_d, k, *loop.kernel_args()[2:])
        compiled.plant.step()
        bindings.plant.step_bindings()
        a_, b_ = compiled.plant, bindings.plant
        for name in ("qpos", "qvel", "qfrc_applied"):
            assert getattr(a_.data, name).tobytes() == getattr(b_.data, name).tobytes(), name
        assert a_.foam.state.tobytes() == b_.foam.state.tobytes()
        edges += a_.foam.edge
        limits += a_.pad_limit() and a_.foam.edge
    assert edges > 100, edges
    assert limits == edges  # pad_limit says so whenever the edge is bottomed out
