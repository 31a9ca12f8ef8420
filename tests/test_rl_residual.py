"""Residual RL (`vicbench train --residual OS`): a = 0 is OS exactly, the offset is clipped, the model runs as RL."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

import vicbench
from vicbench.cli import main
from vicbench.policies import make_policy
from vicbench.rl import make_rl_env, rl_observation_vector
from vicbench.rl.policy import _DecisionView
from vicbench.rl.wrappers import residual_vector

sb3 = pytest.importorskip("stable_baselines3")


def test_residual_env_starts_at_os_and_clips_its_offset():
    env = make_rl_env("disturbed", residual="OS", residual_scale=300.0, max_episode_seconds=0.3)
    twin = gym.make(vicbench.ENV_IDS["disturbed"], decision_every=20, max_episode_seconds=0.3)
    os_policy = make_policy("OS", twin)
    vec, _ = env.reset(seed=4)
    obs, _ = twin.reset(seed=4)
    os_policy.reset(seed=4)
    assert env.observation_space.shape == (len(rl_observation_vector(obs)) + 3,)
    for _ in range(12):
        k_os = os_policy.act(obs)
        np.testing.assert_array_equal(vec, residual_vector(obs, k_os))  # OS's k is in the vector
        np.testing.assert_array_equal(env.stiffness(np.zeros(3)), k_os)  # a = 0: OS exactly
        np.testing.assert_array_equal(env.stiffness(np.ones(3)), np.clip(k_os + 300.0, 200.0, 1000.0))
        np.testing.assert_array_equal(env.stiffness(-2 * np.ones(3)), np.clip(k_os - 300.0, 200.0, 1000.0))
        vec, _, terminated, truncated, _ = env.step(np.zeros(3))
        obs, _, t2, tr2, _ = twin.step(k_os)
        assert (terminated or truncated) == (t2 or tr2)
        if terminated or truncated:
            break


def test_a_residual_model_trains_and_runs_as_rl_alone_and_shielded(tmp_path, capsys):
    out = tmp_path / "res"
    args = ["train", "--algo", "sac", "--residual", "OS", "--condition", "random", "--steps", "60", "--seed", "2"]
    args += ["--out", str(out), "--episode-seconds", "0.5", "--eval-seconds", "0.2", "--learning-starts", "30"]
    assert main([*args, "--no-progress"]) == 0
    meta = json.loads((out / "model.json").read_text())
    assert meta["residual"] == "OS" and meta["action_map"].startswith("k = clip(k_OS + 400 a")
    model = sb3.SAC.load(str(out / "model.zip"), device="cpu")
    env = gym.make(vicbench.ENV_IDS["nominal"], max_episode_seconds=0.1)  # decides every tick
    policy = make_policy("RL", env, path=str(out / "model.zip"))
    base = make_policy("OS", _DecisionView(env, 0.02))  # OS at the model's 20-tick decision period
    obs, _ = env.reset(seed=1)
    policy.reset(seed=1)
    k = policy.act(obs)
    k_os = base.act(obs)
    a = np.clip(model.predict(residual_vector(obs, k_os), deterministic=True)[0].astype(np.float64), -1, 1)
    np.testing.assert_array_equal(k, np.clip(k_os + 400.0 * a, 200.0, 1000.0))
    for name in ("RL+shield", "RL+shield-lower"):
        shielded = make_policy(name, env, path=str(out / "model.zip"))
        obs, _ = env.reset(seed=1)
        shielded.reset(seed=1)
        while True:
            kk = shielded.act(obs)
            assert np.all((kk >= 200.0) & (kk <= 1000.0))
            obs, _, terminated, truncated, _ = env.step(kk)
            if terminated or truncated:
                break
        assert env.unwrapped.episode_record().tank_energy.min() >= env.unwrapped.params.qp.eps
