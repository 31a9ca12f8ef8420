"""The RL comparator: the wrapped task passes SB3's checker, a model trains, saves, and runs as a policy."""

from __future__ import annotations

import numpy as np
import pytest

from vicbench.errors import ConfigError
from vicbench.policies import make_policy
from vicbench.rl import OBS_SCALES, make_rl_env, rl_observation_vector

sb3 = pytest.importorskip("stable_baselines3")


def test_rl_wrapper_spaces_scaling_and_action_map():
    env = make_rl_env("nominal", decision_every=10, max_episode_seconds=0.2)
    obs, _ = env.reset(seed=0)
    assert (
        obs.shape
        == env.observation_space.shape
        == (sum(3 if k not in ("tank_energy", "time", "phase") else 1 for k in OBS_SCALES),)
    )
    np.testing.assert_allclose(env.stiffness(np.array([-1.0, 0.0, 1.0])), [200.0, 600.0, 1000.0])
    _, _, _, _, info = env.step(np.array([1.0, 1.0, 1.0], dtype=np.float32))
    rec = env.unwrapped.episode_record()
    assert np.all(rec.stiffness == 1000.0) and info["ticks"] == 10
    from stable_baselines3.common.env_checker import check_env

    check_env(make_rl_env("disturbed", decision_every=10, max_episode_seconds=0.2), warn=False)


def test_sb3_model_trains_saves_and_runs_as_a_benchmark_policy(tmp_path):
    env = make_rl_env("nominal", decision_every=20, max_episode_seconds=0.5)
    model = sb3.PPO("MlpPolicy", env, n_steps=32, batch_size=16, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=64)
    path = tmp_path / "ppo.zip"
    model.save(str(path))

    bench_env = make_rl_env("nominal", decision_every=20, max_episode_seconds=0.5).unwrapped
    policy = make_policy("SB3", bench_env, path=str(path), algo="PPO")
    obs, _ = bench_env.reset(seed=1)
    k = policy.act(obs)
    assert k.shape == (3,) and np.all((k >= 200.0) & (k <= 1000.0))
    expected, _ = model.predict(rl_observation_vector(obs), deterministic=True)
    np.testing.assert_allclose(k, 200.0 + 0.5 * (np.clip(expected, -1, 1) + 1.0) * 800.0)
    with pytest.raises(ConfigError, match="no stable-baselines3 model"):
        make_policy("SB3", bench_env, path=str(tmp_path / "missing.zip"))
    with pytest.raises(ConfigError, match="algo"):
        make_policy("SB3", bench_env, path=str(path), algo="DQN")
