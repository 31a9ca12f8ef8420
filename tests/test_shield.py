"""The passivity shield: exact on one tick, T >= eps under adversarial and random proposals, identity otherwise."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import qpsolvers
from helpers import K_MAX, K_MIN, RandomStiffness, TankDrainer, run_episode, tank_obs
from hypothesis import given, settings
from hypothesis import strategies as st

import vicbench
from vicbench.policies import ShieldedPolicy, make_policy, shielded
from vicbench.policies.registry import policy_label
from vicbench.policies.shield import PROJECTION_MARGIN, project_onto_tank_set, tank_row


def _env(condition, decision_every, seconds=5.0, **kwargs):
    return gym.make(vicbench.ENV_IDS[condition], decision_every=decision_every, max_episode_seconds=seconds, **kwargs)


@pytest.mark.parametrize("decision_every", [1, 20])
@pytest.mark.parametrize("condition", ["nominal", "disturbed"])
def test_shield_keeps_the_tank_above_eps_under_the_tank_draining_adversary(condition, decision_every):
    env = _env(condition, decision_every)
    eps = env.unwrapped.params.qp.eps
    bare = run_episode(env, TankDrainer())
    assert bare.tank_energy.min() < eps, "the adversary must drain the unshielded tank, else the test proves nothing"
    policy = shielded(TankDrainer(), env)
    rec = run_episode(env, policy)
    assert rec.tank_energy.min() >= eps
    stats = policy.episode_stats()
    assert stats["shield_changed"] > 0 and stats["shield_decisions"] == -(-len(rec.t) // decision_every)
    assert 0.0 < stats["shield_mean_change"] <= stats["shield_max_change"] <= np.sqrt(3) * (K_MAX - K_MIN) + 1e-9


@pytest.mark.parametrize(("condition", "decision_every"), [("nominal", 20), ("disturbed", 1), ("disturbed", 20)])
def test_shield_keeps_the_tank_above_eps_under_random_proposals(condition, decision_every):
    env = _env(condition, decision_every, params={"randomize_disturbances": True})
    for seed in (3, 4):
        rec = run_episode(env, shielded(RandomStiffness(), env), seed=seed)
        assert rec.tank_energy.min() >= env.unwrapped.params.qp.eps


@pytest.mark.parametrize("tank_damping", ["eq16", "applied"])
def test_one_tick_row_is_the_env_tank_update_bit_for_bit(tank_damping):
    env = _env("disturbed", 1, seconds=3.0, params={"tank_damping": tank_damping})
    obs, _ = env.reset(seed=1)
    rng = np.random.default_rng(0)
    for _ in range(2500):
        k = rng.uniform(K_MIN, K_MAX, 3)
        row = tank_row(obs, env)
        obs, _, terminated, truncated, _ = env.step(k)
        assert row.predicted(k) == obs["tank_energy"][0]
        if terminated or truncated:
            break


_vec = st.lists(st.floats(-0.3, 0.3, allow_nan=False), min_size=3, max_size=3)
_k = st.lists(st.floats(K_MIN, K_MAX, allow_nan=False), min_size=3, max_size=3)


@settings(max_examples=300, deadline=None)
@given(e=_vec, v=_vec, tank=st.floats(0.3, 0.6), k_prev=_k, proposal=_k, decision_every=st.sampled_from([1, 20]))
def test_projection_is_the_identity_on_respecting_proposals_and_the_euclidean_projection_otherwise(
    e, v, tank, k_prev, proposal, decision_every
):
    env = _PROJECTION_ENVS[decision_every]
    row = tank_row(tank_obs(e, v, tank, k_prev), env)
    p = np.array(proposal)
    k = project_onto_tank_set(p, row, np.full(3, K_MAX))
    assert np.all(k >= K_MIN) and np.all(k <= K_MAX)
    if row.satisfied(p):
        assert k is p  # the very array: bit for bit
        return
    if not row.open or not row.predicted(np.where(np.array(row.c) > 0, K_MAX, K_MIN)) >= row.floor + PROJECTION_MARGIN:
        np.testing.assert_array_equal(k, np.full(3, K_MIN))  # empty set: the passive answer
        return
    assert row.satisfied(k)
    # Reference: the same projection by a general QP solver (Clarabel): min |k - p|^2 s.t. row, box.
    c = np.array(row.c)
    base = row.predicted(np.full(3, K_MIN))
    ref = qpsolvers.solve_qp(
        np.eye(3),
        -p,
        G=-c[None, :],
        h=np.array([base - row.floor - PROJECTION_MARGIN - c @ np.full(3, K_MIN)]),
        lb=np.full(3, K_MIN),
        ub=np.full(3, K_MAX),
        solver="clarabel",
    )
    assert ref is not None
    # No feasible point is closer than ours (Clarabel's answer is feasible to its tolerance) ...
    assert np.linalg.norm(k - p) <= np.linalg.norm(ref - p) + 1e-6 * (1.0 + np.linalg.norm(ref - p))
    # ... and ours meets the KKT conditions: k = clip(p + lam c) with one lam >= 0 and the row active.
    free = (k > K_MIN + 1e-9) & (k < K_MAX - 1e-9) & (np.abs(c) > 0)
    if free.any():
        j = int(np.argmax(np.where(free, np.abs(c), 0.0)))
        lam = float((k[j] - p[j]) / c[j])
        assert lam >= -1e-9
        np.testing.assert_allclose(k, np.clip(p + lam * c, K_MIN, K_MAX), rtol=0, atol=1e-6)
        assert abs(row.predicted(k) - row.floor - PROJECTION_MARGIN) <= 1e-9


_PROJECTION_ENVS = {n: _env("nominal", n, seconds=1.0).unwrapped for n in (1, 20)}


def test_shield_names_build_shielded_policies_and_labels():
    env = _env("nominal", 1, seconds=0.1)
    policy = make_policy("HS+shield", env)
    assert isinstance(policy, ShieldedPolicy) and policy.name == "HS+shield"
    assert policy_label("RL+shield") == "RL+shield"
    assert policy_label("mypkg.mod:Cls+shield") == "Cls+shield"
    obs, _ = env.reset(seed=0)
    policy.reset(seed=0)
    k = policy.act(obs)
    row = tank_row(obs, env)
    assert row.satisfied(np.full(3, K_MAX)) == np.array_equal(k, np.full(3, K_MAX))


def test_shield_reports_errors_of_the_wrapped_policy():
    from vicbench.errors import ConfigError
    from vicbench.policies import PolicyError

    env = _env("nominal", 1, seconds=0.1)

    class Bad:
        def reset(self, seed=None):
            pass

        def act(self, obs):
            return np.array([np.nan, 1.0, 1.0])

    obs, _ = env.reset(seed=0)
    with pytest.raises(PolicyError, match="3 finite numbers"):
        shielded(Bad(), env).act(obs)
    with pytest.raises(ConfigError, match="reserve"):
        shielded(Bad(), env, reserve=-1.0)
    with pytest.raises(ConfigError, match="reset"):
        shielded(object(), env)  # type: ignore[arg-type]


def test_shielded_policies_run_in_the_benchmark_and_report_their_changes(tmp_path):
    import pandas as pd

    from vicbench.cli import main

    out = tmp_path / "run"
    args = ["run", "--suite", "smoke", "--policies", "HS,HS+shield", "--conditions", "disturbed", "--seeds", "1"]
    main([*args, "--workers", "1", "--out", str(out), "--no-figures", "--no-progress"])
    rows = pd.read_csv(out / "episodes.csv").set_index("policy")
    assert set(rows.index) == {"HS", "HS+shield"} and (rows["status"] == "ok").all()
    assert rows.loc["HS", "tank_below_eps_steps"] > 0  # 5 s of HS drain the tank
    shielded_row = rows.loc["HS+shield"]
    assert shielded_row["tank_below_eps_steps"] == 0 and shielded_row["tank_min"] >= 0.4
    assert shielded_row["stat_shield_changed"] > 0
    assert shielded_row["stat_shield_decisions"] == shielded_row["decisions"]


def test_os_respects_its_own_tank_row_so_the_shield_leaves_it_bit_for_bit_unchanged():
    # A tank started 0.05 J above its floor (x0 = 0.95), so that the tank row binds: with the default 0.5 J tank
    # OS's row does not bind in the nominal task on the shipped reference (taught through the plastic touch-down)
    records, stats = [], {}
    for name in ("OS", "OS+shield"):
        env = _env("nominal", 1, seconds=8.5, params={"qp.x0": 0.95})
        policy = make_policy(name, env)
        records.append(run_episode(env, policy).stiffness)
        stats = policy.episode_stats()
    assert stats["inner_tank_active"] > 0  # the tank row did bind: OS sits on its boundary there
    assert stats["shield_changed"] == 0
    np.testing.assert_array_equal(records[0], records[1])
