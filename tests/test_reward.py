"""The reward's one home (vicbench.envs.reward): env and RL rewards against the episode record, decision by decision."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import vicbench
from vicbench.envs.reward import DecisionTerms, weighted_reward
from vicbench.rl import make_rl_env

EVERY = 7  # ticks per decision: the sums must cover exactly each decision's ticks


def _record_terms(rec, lo: int, hi: int, p, k: np.ndarray) -> tuple[float, float, float]:
    """Force, position and stiffness terms of ticks [lo, hi) recomputed from the record (the oracle)."""
    w = p.reward
    n = hi - lo
    stroke = rec.phase[lo:hi] % 2 == 0
    fs = (rec.force_true[lo:hi, 2] - rec.ref_force[lo:hi, 2]) / w.force_scale
    force = w.force * float(np.sum(np.where(stroke, fs * fs, 0.0))) / n
    e = rec.pos[lo:hi] - rec.ref_pos[lo:hi]
    position = w.position * float(np.sum(e * e)) / w.position_scale**2 / n
    k_min, k_max = np.array(p.qp.k_min), np.array(p.qp.k_max)
    stiffness = w.stiffness * float(np.mean((k - k_min) / (k_max - k_min)))
    return force, position, stiffness


def test_the_env_reward_is_its_record_decision_by_decision() -> None:
    env = gym.make(vicbench.ENV_IDS["nominal"], decision_every=EVERY, max_episode_seconds=2.5)
    u = env.unwrapped
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    lo, contact = 0, 0
    while True:
        k = rng.uniform(u.action_space.low, u.action_space.high)
        _, reward, term, trunc, info = env.step(k)
        hi = info["ticks"]
        rec = u.episode_record()
        force, position, stiffness = _record_terms(rec, lo, hi, u.params, k)
        assert -info["reward_force"] == pytest.approx(force, rel=1e-9, abs=1e-15)
        assert -info["reward_position"] == pytest.approx(position, rel=1e-9)
        assert -info["reward_stiffness"] == pytest.approx(stiffness, rel=1e-12)
        assert reward == pytest.approx(-(force + position + stiffness), rel=1e-9)
        terms = u.last_decision
        assert isinstance(terms, DecisionTerms) and terms.ticks == hi - lo
        assert terms.force_error == pytest.approx(force / u.params.reward.force, rel=1e-9, abs=1e-15)
        contact += force > 0.0
        lo = hi
        if term or trunc:
            break
    assert contact > 10  # the force term was exercised


def test_weighted_reward_adds_the_stop_penalty_only_at_a_stop() -> None:
    from vicbench.envs.params import RewardWeights

    w = RewardWeights(force=2.0, position=3.0, stiffness=0.5, stop_penalty=100.0)
    terms = DecisionTerms(ticks=4.0, force_sq=8.0, position_sq=4.0, stiffness=1.5)
    reward, force, position, stiffness = weighted_reward(terms, w, stopped=False)
    assert (force, position, stiffness) == (4.0, 3.0, 0.25)
    assert reward == -7.25
    assert weighted_reward(terms, w, stopped=True)[0] == -107.25


def test_the_rl_force_term_is_the_decisions_mean_scaled_force_error_from_the_record() -> None:
    env = make_rl_env("nominal", decision_every=EVERY, max_episode_seconds=2.5)
    base = env.unwrapped
    env.reset(seed=1)
    rng = np.random.default_rng(1)
    scale = base.params.reward.force_scale
    lo, contact = 0, 0
    while True:
        _, _, term, trunc, info = env.step(rng.uniform(-1.0, 1.0, 3))
        hi = info["ticks"]
        rec = base.episode_record()
        stroke = rec.phase[lo:hi] % 2 == 0
        fs = (rec.force_true[lo:hi, 2] - rec.ref_force[lo:hi, 2]) / scale
        expected = float(np.sum(np.where(stroke, fs * fs, 0.0))) / (hi - lo)
        assert -info["rl_reward_terms"]["force"] == pytest.approx(expected, rel=1e-9, abs=1e-15)
        contact += expected > 0.0
        lo = hi
        if term or trunc:
            break
    assert contact > 10
