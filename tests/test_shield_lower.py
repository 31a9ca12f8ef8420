"""The lower-only shield (``NAME+shield-lower``): T >= eps, never stiffer than the proposal, the optimal such k."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import qpsolvers
from helpers import K_MAX, K_MIN, RandomStiffness, TankDrainer, tank_obs
from hypothesis import given, settings
from hypothesis import strategies as st

import vicbench
from vicbench.policies import make_policy
from vicbench.policies.registry import policy_label
from vicbench.policies.shield import PROJECTION_MARGIN, project_onto_tank_set, tank_row
from vicbench.policies.shield_lower import LowerOnlyShieldedPolicy, project_lower_only, shielded_lower


class Recorder:
    """Wraps a policy and keeps its proposals, so the test can compare the shield's output with them."""

    def __init__(self, inner):
        self.inner, self.proposals = inner, []

    def reset(self, seed=None):
        self.inner.reset(seed=seed)

    def act(self, obs):
        p = np.asarray(self.inner.act(obs), dtype=np.float64)
        self.proposals.append(p.copy())
        return p


def _env(condition, decision_every, seconds=5.0, **kwargs):
    return gym.make(vicbench.ENV_IDS[condition], decision_every=decision_every, max_episode_seconds=seconds, **kwargs)


# Random proposals drawn anew every tick average out: on the disturbed program's first 5 s they never bring the
# tank near eps (tank minimum 0.41 J on seeds 0-3, eps 0.40), so that case would prove nothing and is left out.
CASES = [
    (proposer, condition, every)
    for proposer in (TankDrainer, RandomStiffness)
    for condition, every in (("nominal", 20), ("disturbed", 1), ("disturbed", 20))
    if not (proposer is RandomStiffness and every == 1)
]


@pytest.mark.parametrize(("proposer", "condition", "decision_every"), CASES)
def test_lower_only_shield_holds_the_tank_and_never_stiffens(condition, decision_every, proposer):
    env = _env(condition, decision_every)
    eps = env.unwrapped.params.qp.eps
    rec = Recorder(proposer())
    policy = shielded_lower(rec, env)
    obs, _ = env.reset(seed=2)
    policy.reset(seed=2)
    outputs = []
    while True:
        k = policy.act(obs)
        outputs.append(k.copy())
        obs, _, terminated, truncated, _ = env.step(k)
        if terminated or truncated:
            break
    record = env.unwrapped.episode_record()
    assert record.tank_energy.min() >= eps
    proposals = np.clip(np.array(rec.proposals), K_MIN, K_MAX)
    outputs = np.array(outputs)
    assert np.all(outputs <= proposals)  # exactly: never stiffer than the (box-clipped) proposal
    stats = policy.episode_stats()
    assert stats["shield_changed"] > 0, "the proposals must need the shield, else the test proves nothing"
    if proposer is TankDrainer:  # the Euclidean shield, on the same proposals, does stiffen somewhere
        env2 = _env(condition, decision_every)
        obs, _ = env2.reset(seed=2)
        stiffened = False
        while not stiffened:
            p = TankDrainer().act(obs)
            row = tank_row(obs, env2, reserve=policy.reserve)
            k = project_onto_tank_set(p, row, np.full(3, K_MAX))
            stiffened = bool(np.any(k > p))
            obs, _, terminated, truncated, _ = env2.step(k)
            if terminated or truncated:
                break
        assert stiffened, "the Euclidean projection raises some k_j on this episode; the lower-only one must not"


_vec = st.lists(st.floats(-0.3, 0.3, allow_nan=False), min_size=3, max_size=3)
_k = st.lists(st.floats(K_MIN, K_MAX, allow_nan=False), min_size=3, max_size=3)
_prop = st.lists(st.floats(K_MIN - 100.0, K_MAX + 100.0, allow_nan=False), min_size=3, max_size=3)


_ENVS = {n: _env("nominal", n, seconds=1.0).unwrapped for n in (1, 20)}


@settings(max_examples=300, deadline=None)
@given(e=_vec, v=_vec, tank=st.floats(0.3, 0.6), k_prev=_k, proposal=_prop, decision_every=st.sampled_from([1, 20]))
def test_lower_only_projection_is_the_reference_qp_solution(e, v, tank, k_prev, proposal, decision_every):
    row = tank_row(tank_obs(e, v, tank, k_prev), _ENVS[decision_every])
    p = np.array(proposal)
    k = project_lower_only(p, row, np.full(3, K_MAX))
    cap = np.clip(p, K_MIN, K_MAX)
    assert np.all(k >= K_MIN) and np.all(k <= cap)
    if np.array_equal(p, cap) and row.satisfied(p):
        assert k is p  # the very array: bit for bit
        return
    c = np.array(row.c)
    target = row.floor + PROJECTION_MARGIN
    if not row.open or not row.predicted(np.where(c > 0, cap, K_MIN)) >= target:
        np.testing.assert_array_equal(k, np.full(3, K_MIN))  # softening cannot pay: the passive answer
        return
    assert row.satisfied(k)
    # Reference: min |k - p|^2 s.t. the row, k_min <= k <= clip(p), by a general QP solver (Clarabel).
    base = row.predicted(np.full(3, K_MIN))
    ref = qpsolvers.solve_qp(
        np.eye(3),
        -cap,
        G=-c[None, :],
        h=np.array([base - target - c @ np.full(3, K_MIN)]),
        lb=np.full(3, K_MIN),
        ub=cap,
        solver="clarabel",
    )
    assert ref is not None
    assert np.linalg.norm(k - cap) <= np.linalg.norm(ref - cap) + 1e-6 * (1.0 + np.linalg.norm(ref - cap))
    # ... and ours meets the KKT conditions: k = clip(cap + lam c, k_min, cap), lam >= 0, the row active
    # when anything moved; only the draining axes (c_j < 0) move.
    assert np.all(k[c >= 0] == cap[c >= 0])
    free = (k > K_MIN + 1e-9) & (k < cap - 1e-9)
    if free.any():
        j = int(np.argmax(np.where(free, np.abs(c), 0.0)))
        lam = float((k[j] - cap[j]) / c[j])
        assert lam >= -1e-9
        np.testing.assert_allclose(k, np.clip(cap + lam * c, K_MIN, cap), rtol=0, atol=1e-6)
        assert abs(row.predicted(k) - target) <= 1e-9


def test_shield_lower_is_selected_by_name_and_labelled():
    env = _env("nominal", 1, seconds=0.1)
    policy = make_policy("HS+shield-lower", env)
    assert isinstance(policy, LowerOnlyShieldedPolicy) and policy.name == "HS+shield-lower"
    assert type(make_policy("HS+shield", env)).__name__ == "ShieldedPolicy"
    assert policy_label("RL+shield-lower") == "RL+shield-lower"
    assert policy_label("mypkg.mod:Cls+shield-lower") == "Cls+shield-lower"
    obs, _ = env.reset(seed=0)
    policy.reset(seed=0)
    k = policy.act(obs)
    assert np.all(k <= K_MAX) and (tank_row(obs, env).satisfied(k) or np.array_equal(k, np.full(3, K_MIN)))
