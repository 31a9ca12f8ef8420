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
from vicbench.robot.mujoco_model import COMPRESS_TRAVEL, PAD_LIMIT_JOINTS, tilt_limit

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

    def at_a_stop(plant) -> None:  # the layer sits at a travel or tilt stop (within 1 mm / 0.02 rad)
        q = {n: plant.data.qpos[m.jnt_qposadr[j]] for n, j in ids.items()}
        slide = q["sponge_compress"] <= -COMPRESS_TRAVEL * h + 1e-3
        tilt = any(abs(q[n]) >= bounds[n] - 0.02 for n in bounds)
        bottomed.append(bool(slide or tilt))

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
