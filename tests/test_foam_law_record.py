"""The table's normal force is the foam law's on every contact tick without ``pad_limit`` (issue 17, item 4).

The record carries ``foam_force`` (the law's force each tick) and ``pad_limit`` (a travel or tilt limit of
the pad's contact layer carried force); a limit engages only with the foam bottomed out, and the metrics count
it (``pad_limit_ticks``) and measure the worst law-vs-table gap elsewhere (``foam_law_gap``).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import vicbench
from vicbench.envs.disturbances import TableShake
from vicbench.metrics import compute_metrics
from vicbench.policies import make_policy
from vicbench.robot.mujoco_model import COMPRESS_TRAVEL, FACE_CORNER_SITES, PAD_LIMIT_JOINTS, tilt_limit

LAW_TOLERANCE = 5.0  # N


def _run(env: gym.Env, label: str, seed: int = 0, per_tick=None) -> vicbench.EpisodeRecord:
    policy = make_policy(label, env)
    obs, _ = env.reset(seed=seed)
    policy.reset(seed=seed)
    assert env.unwrapped.params.decision_every == 1  # one env step = one physics step: per_tick sees each
    plant = env.unwrapped.loop.plant
    done = False
    while not done:
        obs, _, term, trunc, _ = env.step(policy.act(obs))
        if per_tick is not None:
            per_tick(plant)
        done = term or trunc
    return env.unwrapped.episode_record()


def test_hs_under_a_1hz_shake_follows_the_law_except_where_the_pad_is_bottomed_out() -> None:
    shake = TableShake(name="shake", phase=0, delay=2.0, amplitude=0.043, frequency=1.0, duration=3.8)
    env = gym.make(
        vicbench.ENV_IDS["nominal"], disturbances=[shake], params={"safety_stop": False}, max_episode_seconds=5.0
    )
    u = env.unwrapped
    sponge, tool = u.params.scene.sponge, u.params.scene.tool
    h = sponge.pad_thickness
    m = u.loop.plant.model
    ids = {name: m.joint(name).id for name in PAD_LIMIT_JOINTS}
    bounds = {
        "sponge_tilt_x": tilt_limit(sponge, tool.pad_size[1] / 2.0),
        "sponge_tilt_y": tilt_limit(sponge, tool.pad_size[0] / 2.0),
    }
    bottomed: list[bool] = []

    corners = [m.site(name).id for name in FACE_CORNER_SITES]
    surface = m.site("table_surface").id
    cap = u.loop.plant.foam.law.cap_compression

    def at_a_stop(plant) -> None:  # the layer at a travel or tilt stop (within 1 mm / 0.02 rad), or the face's edge
        q = {n: plant.data.qpos[m.jnt_qposadr[j]] for n, j in ids.items()}  # (a corner of the undeformed face)
        slide = q["sponge_compress"] <= -COMPRESS_TRAVEL * h + 1e-3  # below the table by the cap or more
        tilt = any(abs(q[n]) >= bounds[n] - 0.02 for n in bounds)
        p = plant.data.site_xpos
        edge = max(p[surface, 2] - p[c, 2] for c in corners) >= cap - 1e-12
        bottomed.append(bool(slide or tilt or edge))

    rec = _run(env, "HS", per_tick=at_a_stop)
    env.close()
    assert len(bottomed) == rec.steps
    contact = rec.in_contact & ~rec.pad_limit
    gap = np.abs(rec.force_true[:, 2] - rec.foam_force)
    assert contact.sum() > 1000
    assert gap[contact].max() <= LAW_TOLERANCE, gap[contact].max()
    # the shake tips the saturated arm over: the layer reaches its stops, and only there does a limit carry force
    assert rec.pad_limit.sum() > 100
    assert np.all(np.asarray(bottomed)[rec.pad_limit])
    m_ = compute_metrics(rec)
    assert m_["pad_limit_ticks"] == int(rec.pad_limit.sum())
    assert m_["foam_law_gap"] == pytest.approx(gap[contact].max())
    assert np.all(rec.foam_force >= 0.0)


@pytest.mark.parametrize("label", ["LS", "HS", "OS"])
@pytest.mark.parametrize("condition", ["nominal", "disturbed"])
def test_benchmark_episodes_follow_the_foam_law(label: str, condition: str) -> None:
    params = {"randomize_disturbances": True} if condition == "disturbed" else None
    env = gym.make(vicbench.ENV_IDS[condition], params=params, max_episode_seconds=4.0)
    rec = _run(env, label, seed=1)
    env.close()
    m = compute_metrics(rec)
    assert rec.in_contact.sum() > 500
    assert m["foam_law_gap"] <= LAW_TOLERANCE, (label, condition, m["foam_law_gap"], m["pad_limit_ticks"])
    pressed = rec.in_contact & (rec.foam_force > 1.0)
    assert pressed.sum() > 500  # the law carries the contact (not a bypass of zeros)


def test_a_record_without_the_new_fields_loads_with_their_fill(tmp_path) -> None:
    from vicbench.episode_record import ARRAY_FIELDS, OPTIONAL_FIELDS, EpisodeRecord, allocate_record

    arrays = {k: v for k, v in allocate_record(5).items() if k not in OPTIONAL_FIELDS}
    rec = EpisodeRecord(**arrays)
    assert rec.foam_force.shape == (5,) and not rec.pad_limit.any()
    path = tmp_path / "old.npz"
    np.savez(path, **arrays, __header__=np.array('{"format": "vicbench.episode_record", "version": 1}'),
             __facts__=np.array("{}"))  # fmt: skip
    loaded = EpisodeRecord.load(path)
    assert set(ARRAY_FIELDS) <= set(vars(loaded)) and loaded.pad_limit.dtype == bool


def _pressed_tilted(contact: str, conform_rate: float, tilt_deg: float) -> tuple[float, float, float]:
    """The holder tipped ``tilt_deg`` about tool x, pressed 25 mm into the table at 1000 N/m and dragged along
    y (the shear springs loaded by friction): the layer's tilt against the table (deg), the largest
    ``|F_z - law|`` (N) and the mean law force (N) over the drag."""
    from vicbench.closed_loop import ClosedLoop
    from vicbench.robot.scene_params import SceneParams, SpongeContactParams

    loop = ClosedLoop(SceneParams(sponge=SpongeContactParams(contact=contact, conform_rate=conform_rate)))
    plant = loop.plant
    x0, r0 = loop.tcp_pose()
    a = np.radians(tilt_deg)
    tip = np.array([[1.0, 0.0, 0.0], [0.0, np.cos(a), -np.sin(a)], [0.0, np.sin(a), np.cos(a)]])
    r_d = r0 @ tip
    k = np.full(3, 1000.0)
    skin = plant.model.body("sponge_skin").id
    gaps, laws, tilts = [], [], []
    for i in range(4000):
        y = x0[1] + (0.0 if i < 1500 else 2e-5 * (i - 1500))
        loop.tick(np.array([x0[0] + 0.1, y, plant.table_height - 0.025]), r_d, k)
        if i >= 1500 and plant.in_contact() and not plant.pad_limit():
            gaps.append(abs(plant.contact_force()[2] - plant.foam.force))
            laws.append(plant.foam.force)
            normal = plant.data.xmat[skin].reshape(3, 3)[:, 2]
            tilts.append(np.degrees(np.arccos(min(1.0, -normal[2]))))
    assert len(gaps) > 2000
    return float(np.max(tilts)), float(np.max(gaps)), float(np.mean(laws))


def test_the_face_lies_flat_on_the_table_when_the_holder_tips_and_the_force_is_the_laws() -> None:
    """The default contact (one point, the face held flat) against its two ablations, the same press and drag
    with the holder tipped 15 degrees: without the conforming torque the layer tips with the holder and the
    shear springs, loaded by friction, push along the table's normal; the box on its corners rocks."""
    tilt, gap, law = _pressed_tilted("face", 0.5, 15.0)
    assert law > 10.0  # pressed
    assert tilt < 5.0, tilt  # what is left: the friction's moment about the hinge (the compressed face is below it)
    assert gap < 1.0, gap
    tilt_free, gap_free, _ = _pressed_tilted("face", 0.0, 15.0)
    assert tilt_free > 10.0, tilt_free  # the ablation: the face follows the holder, not the table
    assert gap_free > 2.0 * gap, (gap_free, gap)
    _, gap_corners, _ = _pressed_tilted("corners", 0.5, 15.0)
    assert gap_corners > gap, (gap_corners, gap)


def test_the_face_servo_is_validated() -> None:
    from vicbench.errors import ConfigError
    from vicbench.robot.scene_params import SpongeContactParams

    with pytest.raises(ConfigError, match=r"SpongeContactParams\.contact"):
        SpongeContactParams(contact="edges")
    with pytest.raises(ConfigError, match=r"SpongeContactParams\.conform_rate"):
        SpongeContactParams(conform_rate=2.5)


@pytest.mark.parametrize("thickness", [0.02, 0.03, 0.08])
def test_the_face_servo_gains_come_from_the_layers_inertia_about_its_own_axes(thickness: float) -> None:
    """Critically damped at ``conform_rate`` / timestep on the layer box's inertia about its x and y (the tilt
    axes), m (b^2 + c^2) / 12 (MuJoCo stores the principal inertia sorted by size, not in the box's axes)."""
    from vicbench.kernels import foam as fk
    from vicbench.robot.plant import MocaPlant
    from vicbench.robot.scene_params import SceneParams, SpongeContactParams

    scene = SceneParams(sponge=SpongeContactParams(thickness=thickness, conform_rate=0.5))
    plant = MocaPlant(scene)
    par, _ = plant.foam.kernel_args()
    sx, sy, sz = scene.tool.pad_size
    m = scene.tool.skin_mass
    omega = 0.5 / scene.timestep
    for kp, kd, (b, c) in ((fk.FP_TILT_X_KP, fk.FP_TILT_X_KD, (sy, sz)), (fk.FP_TILT_Y_KP, fk.FP_TILT_Y_KD, (sx, sz))):
        inertia = m * (b * b + c * c) / 12.0
        assert par[kp] == pytest.approx(inertia * omega**2, rel=1e-9)
        assert par[kd] == pytest.approx(2.0 * inertia * omega, rel=1e-9)
    assert par[fk.FP_CONFORM] == 1.0
    off = MocaPlant(SceneParams(sponge=SpongeContactParams(thickness=thickness, contact="corners")))
    assert off.foam.kernel_args()[0][fk.FP_CONFORM] == 0.0


def test_a_whole_hs_episode_follows_the_law_and_the_box_on_its_corners_does_not() -> None:
    """HS's whole nominal episode (seed 0, 62 s, the stiff arm dragging the pad at 40 N): within 5 N of the law on
    every contact tick with the default contact; the ablation (the box resting on its corners, one change) is
    off by more on the ticks where the box lands back on all four (docs/contact.md)."""
    gaps = {}
    for contact in ("face", "corners"):
        env = gym.make(vicbench.ENV_IDS["nominal"], params={"scene.sponge.contact": contact})
        rec = _run(env, "HS", seed=0)
        env.close()
        m = compute_metrics(rec)
        assert rec.in_contact.sum() > 30000 and m["pad_limit_ticks"] == 0
        gaps[contact] = m["foam_law_gap"]
    assert gaps["face"] <= LAW_TOLERANCE, gaps
    assert gaps["corners"] > 2.0 * LAW_TOLERANCE, gaps


def _landing(touchdown: str) -> list[tuple[float, float]]:
    """The TCP driven onto the table at k = 1000 N/m (it lands at about 0.57 m/s): (table F_z, law) for the first
    five contact ticks."""
    from vicbench.closed_loop import ClosedLoop
    from vicbench.robot.scene_params import SceneParams, SpongeContactParams

    loop = ClosedLoop(SceneParams(sponge=SpongeContactParams(touchdown=touchdown)))
    x0, r0 = loop.tcp_pose()
    x_d = np.array([x0[0] + 0.1, x0[1], loop.plant.params.table_height - 0.04])
    k = np.full(3, 1000.0)
    plant, ticks = loop.plant, []
    for _ in range(1500):
        loop.controller.compute_into(*loop.kernel_args()[:2], x_d, r0, k, *loop.kernel_args()[2:])
        plant.step()
        if plant.in_contact():
            if not ticks:
                assert plant.foam.compression_rate > 0.5  # a fast landing
            ticks.append((float(plant.contact_force()[2]), plant.foam.force))
            if len(ticks) == 5:
                return ticks
    raise AssertionError("the pad never landed")


def test_a_plastic_touch_down_puts_no_layer_momentum_on_the_table() -> None:
    """Landing at 0.57 m/s: the inertial touch-down stops the 30 g layer through the contact, 9 N on the table
    against the law's 0 on the first contact tick (the momentum m v = 0.017 N s, half of it in that tick); the
    plastic one gives the face the table's velocity, and every contact tick of the landing is within 5 N of the
    law (the first one carries only the penetration the step reached before the contact was found)."""
    inertial, plastic = _landing("inertial"), _landing("plastic")
    assert inertial[0][1] == plastic[0][1] == 0.0  # the law has not started on the first contact tick
    assert inertial[0][0] > 7.0
    assert plastic[0][0] < inertial[0][0] / 3.0
    assert max(abs(f - law) for f, law in plastic) <= LAW_TOLERANCE, plastic


def test_the_shaken_ls_landings_carry_the_layer_momentum_only_when_inertial() -> None:
    """LS on the paper's disturbed program (seed 1, 30 mm), where the table rises into the pad at about 0.35 m/s:
    on the ticks the pad lands (contact after a tick without), the table force is 4.8 N above the law with the
    inertial touch-down (stopping 30 g at 0.35 m/s; 5.6 N on the reference taught through the inertial plant) and
    within 0.6 N of it with the plastic one, which keeps every contact tick of the episode within 5 N."""
    worst = {}
    for touchdown in ("plastic", "inertial"):
        params = {"randomize_disturbances": True, "scene.sponge.touchdown": touchdown}
        env = gym.make(vicbench.ENV_IDS["disturbed"], params=params)
        rec = _run(env, "LS", seed=1)
        env.close()
        c = rec.in_contact
        landings = np.flatnonzero(c[1:] & ~c[:-1]) + 1
        landings = landings[~rec.pad_limit[landings]]
        assert landings.size >= 4  # the stroke's touch-down and the shake's re-landings
        worst[touchdown] = float(np.abs(rec.force_true[landings, 2] - rec.foam_force[landings]).max())
        if touchdown == "plastic":
            assert compute_metrics(rec)["foam_law_gap"] <= LAW_TOLERANCE
    assert worst["inertial"] > 4.0 and worst["plastic"] < 1.0, worst
