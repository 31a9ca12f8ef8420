"""The sponge's foam law, measured inside the simulator against the law's own prediction.

Oracles: the documented loading curve (quasi-static compression of the real MOCA scene), the
restitution and peak force of a drop predicted by integrating the law's ODE alone (a rigid body of
the end-effector's Cartesian mass on the same MuJoCo foam contact), the sign of the force at
separation, and the preset arithmetic (CLD 40 % and Gibson-Ashby's densification strain).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vicbench.closed_loop import ClosedLoop
from vicbench.errors import ConfigError
from vicbench.robot.foam import (
    SPONGE_PRESETS,
    FoamContact,
    FoamLaw,
    FoamMaterial,
    drop_restitution,
    sponge_preset,
)
from vicbench.robot.scene_params import SceneParams, SpongeContactParams

AREA = 0.10 * 0.07
LAMBDA_Z = 5.5  # kg: the end-effector's Cartesian inertia along z at the stroke pose


def _law(name: str = "sponge") -> FoamLaw:
    material, h = sponge_preset(name)
    return FoamLaw(material, h, AREA)


@settings(max_examples=300, deadline=None)
@given(
    name=st.sampled_from(sorted(SPONGE_PRESETS)),
    d=st.floats(-0.05, 0.05),
    rate=st.floats(-5.0, 5.0),
    z=st.floats(-1.0, 1.0),
)
def test_force_is_never_tensile_and_zero_out_of_contact(name, d, rate, z):
    law = _law(name)
    f = law.force(d, rate, z)
    assert f >= 0.0
    if d <= 0.0:
        assert f == 0.0
    # Loading branch above the unloading branch, the gap being the hysteresis fraction.
    if d > 0.0:
        load, unload = law.force(d, 0.0, 1.0), law.force(d, 0.0, -1.0)
        assert unload == pytest.approx((1.0 - law.material.hysteresis) * load, rel=1e-12)


@pytest.mark.parametrize("name", sorted(SPONGE_PRESETS))
def test_loading_curve_is_monotone_and_continuous_through_the_cap(name):
    law = _law(name)
    d = np.linspace(1e-6, 0.99 * law.thickness, 4000)
    f = np.array([law.elastic(x) for x in d])
    assert np.all(np.diff(f) > 0.0)
    cap = law.cap_compression
    assert law.elastic(cap * (1 - 1e-9)) == pytest.approx(law.elastic(cap * (1 + 1e-9)), rel=1e-6)
    # tangent_stiffness is the derivative of elastic (central differences).
    for x in (0.1 * cap, 0.5 * cap, 0.95 * cap, 1.2 * cap):
        h = 1e-7
        fd = (law.elastic(x + h) - law.elastic(x - h)) / (2 * h)
        assert law.tangent_stiffness(x) == pytest.approx(fd, rel=1e-5)
    assert law.compression_at(law.elastic(0.3 * cap)) == pytest.approx(0.3 * cap, rel=1e-9)


def test_presets_reproduce_their_rated_numbers():
    # CLD 40 %: the stress at 40 % compression is the rated value (Pa), on the loading branch.
    for name, cld, density in (("sponge", 2800.0, 25.0), ("stiff_pad", 5000.0, 40.0), ("soft_foam", 1500.0, 20.0)):
        law = _law(name)
        assert law.elastic(0.4 * law.thickness) / AREA == pytest.approx(cld, rel=1e-12)
        assert law.material.densification_strain == pytest.approx(1.0 - 1.4 * density / 1200.0)
        assert law.material.youngs_modulus == pytest.approx(20.0 * law.material.plateau_stress)
    assert FoamMaterial() == SPONGE_PRESETS["sponge"][0]  # the dataclass defaults are the default sponge
    with pytest.raises(ConfigError, match=r"SpongeContactParams\.preset: .marshmallow. is not one of .sponge"):
        SpongeContactParams(preset="marshmallow")
    with pytest.raises(ConfigError, match=r"FoamMaterial\.hysteresis"):
        FoamMaterial(hysteresis=1.5)
    with pytest.raises(ConfigError, match=r"FoamMaterial\.hysteresis: expected a number"):
        FoamMaterial(hysteresis="0.3")
    with pytest.raises(ConfigError, match=r"sponge preset: 'x' is not one of"):
        sponge_preset("x")


def test_scene_takes_the_pad_thickness_from_the_sponge():
    scene = SceneParams(sponge=SpongeContactParams(preset="soft_foam"))
    assert scene.tool.pad_size[2] == SPONGE_PRESETS["soft_foam"][1]
    assert SceneParams().tool.pad_size[2] == SPONGE_PRESETS["sponge"][1]


def _press(loop: ClosedLoop, speed: float, depth: float, k: float = 1000.0):
    """Lower x_d from 1 cm above the table to ``depth`` below it at ``speed`` m/s, then raise it back."""
    plant = loop.plant
    x0, r0 = loop.tcp_pose()
    top = np.array([x0[0] + 0.05, x0[1], plant.table_height + 0.01])
    kk = np.full(3, k)
    for _ in range(1500):
        loop.tick(top, r0, kk)
    n = round((depth + 0.01) / speed / plant.params.timestep)
    rows = []
    for i in list(range(n)) + list(range(n, -1, -1)):
        x_d = top - np.array([0.0, 0.0, (depth + 0.01) * i / n])
        loop.tick(x_d, r0, kk)
        f = plant.foam
        rows.append((f.compression, f.compression_rate, f.branch, plant.contact_force()[2], f.force))
    return np.array(rows)


def test_quasi_static_force_compression_curve_is_the_law_within_5_percent():
    """The force MuJoCo's table feels, less the layer's weight, is the documented loading (and unloading) curve."""
    loop = ClosedLoop()
    plant = loop.plant
    law = plant.foam.law
    layer_weight = plant.model.body("sponge_skin").mass[0] * 9.81
    rows = _press(loop, speed=0.02, depth=0.06)
    d, rate, z, f_table = rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3]
    measured = f_table - layer_weight
    band = (d > 0.001) & (d < 0.8 * law.cap_compression)
    loading = band & (rate > 0.001) & (z > 0.999)
    unloading = band & (rate < -0.001) & (z < -0.999)
    assert loading.sum() > 200 and unloading.sum() > 200
    for mask, branch in ((loading, 1.0), (unloading, -1.0)):
        expected = np.array([law.elastic(x) * (1 - 0.5 * law.material.hysteresis * (1 - branch)) for x in d[mask]])
        rel = np.abs(measured[mask] - expected) / expected
        assert rel.max() < 0.05, rel.max()
    # The compared range spans the plateau (10-20 N here) into densification.
    assert measured[loading].min() < 15.0 and measured[loading].max() > 28.0


def _drop_scene(mass: float, material: FoamMaterial, h: float) -> mujoco.MjModel:
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.001
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.gravity = [0.0, 0.0, 0.0]  # the controller compensates the end-effector's weight
    spec.option.noslip_iterations = 3
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    world = spec.worldbody
    table = world.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.3, 0.3, 0.02], pos=[0, 0, -0.02])
    table.name = "table"
    world.add_site(name="surface", pos=[0, 0, 0])
    holder = world.add_body(name="holder", pos=[0, 0, 0.005])
    holder.add_joint(name="drop", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1])
    holder.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.01], mass=mass, contype=0, conaffinity=0)
    holder.add_site(name="face", pos=[0, 0, 0])
    c = SpongeContactParams()
    # The layer hangs below the holder as on the tool (its joint axis points at the surface).
    layer = holder.add_body(name="layer", pos=[0, 0, h / 2.0], quat=[0, 1, 0, 0])
    layer.add_joint(
        name="layer",
        type=mujoco.mjtJoint.mjJNT_SLIDE,
        axis=[0, 0, 1],
        range=[-0.95 * h, 0.3 * h],
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
    )
    pad = layer.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.05, 0.035, h / 2.0], mass=0.03, contype=0)
    pad.name = "pad"
    pad.conaffinity = 0
    spec.add_pair(
        geomname1="pad",
        geomname2="table",
        condim=3,
        friction=[0.9, 0.9, 0.005, 0.0001, 0.0001],
        solref=[c.contact_timeconst, c.contact_dampratio],
        solimp=[*c.contact_impedance, 0.5, 2.0],
    )
    return spec.compile()


@pytest.mark.parametrize(("name", "speed"), [("sponge", 0.1), ("sponge", 0.3), ("stiff_pad", 0.2), ("soft_foam", 0.2)])
def test_drop_restitution_and_peak_force_are_the_laws_prediction(name, speed):
    material, h = sponge_preset(name)
    law = FoamLaw(material, h, AREA)
    e_pred, peak_pred = drop_restitution(law, LAMBDA_Z, speed)
    model = _drop_scene(LAMBDA_Z, material, h)
    data = mujoco.MjData(model)
    c = SpongeContactParams()
    contact = FoamContact(
        law, model, model.site("face").id, model.site("surface").id, model.joint("layer").id, c.layer_stiffness, 0.5
    )
    data.qvel[0] = -speed
    peak, touched = 0.0, False
    for _ in range(5000):
        mujoco.mj_step1(model, data)
        f = contact.apply(model, data)
        mujoco.mj_step2(model, data)
        peak = max(peak, f)
        touched |= contact.compression > 0.0
        if touched and contact.compression < -0.002:
            break
    else:
        pytest.fail("the body never left the pad")
    e_sim = data.qvel[0] / speed
    assert e_sim == pytest.approx(e_pred, abs=0.02), (e_sim, e_pred)
    assert peak == pytest.approx(peak_pred, rel=0.05), (peak, peak_pred)
    assert 0.5 < e_pred < 0.95  # a dissipative pad, as a foam's hysteresis makes it


def test_no_tensile_force_at_separation_in_the_robot_scene():
    """Lifting off, the table never pulls the pad and the force fades to zero with the compression."""
    loop = ClosedLoop()
    rows = _press(loop, speed=0.05, depth=0.04)
    d, f_table, f_law = rows[:, 0], rows[:, 3], rows[:, 4]
    assert np.all(f_table >= -1e-9) and np.all(f_law >= 0.0)
    after = np.nonzero(d < -0.002)[0]
    last_contact = np.nonzero(d > 0.0)[0].max()
    released = after[after > last_contact]
    assert released.size > 0 and np.all(f_table[released] == 0.0)
    # Just before separation the law's force is small: no adhesion holds the pad down.
    assert f_law[last_contact] < 2.0


def test_restitution_prediction_is_analytic_for_a_linear_lossless_pad():
    """With no hysteresis or viscosity the pad is a spring: e = 1 and the peak force is v sqrt(k m)."""
    material = FoamMaterial(hysteresis=0.0, viscous=0.0)
    law = FoamLaw(material, 0.03, AREA)
    speed = 0.005  # shallow enough to stay on the initial slope
    e, peak = drop_restitution(law, LAMBDA_Z, speed)
    assert e == pytest.approx(1.0, abs=1e-3)
    k0 = law.tangent_stiffness(1e-9)
    assert peak == pytest.approx(speed * math.sqrt(k0 * LAMBDA_Z), rel=0.05)


@settings(max_examples=400, deadline=None)
@given(
    name=st.sampled_from(sorted(SPONGE_PRESETS)),
    d=st.floats(-0.05, 0.08),
    rate=st.floats(-5.0, 5.0),
    z=st.floats(-1.0, 1.0),
    step=st.floats(-0.01, 0.01),
)
def test_the_compiled_law_is_the_python_law_bit_for_bit(name, d, rate, z, step):
    """``kernels.foam`` against :class:`FoamLaw` (its oracle), through the cap and both branches."""
    from vicbench.kernels import foam as fk

    law = _law(name)
    par = np.zeros(fk.FP_SIZE)
    par[: fk.FP_LAYER_K] = law.kernel_params()
    assert fk.elastic(par, d) == law.elastic(d)
    assert fk.force(par, d, rate, z) == law.force(d, rate, z)
    assert fk.next_branch(par, z, step) == law.next_branch(z, step)
