"""A ``vicbench train`` model's ``model.json``: bad values and another algorithm's zip are named errors."""

from __future__ import annotations

import json
import shutil

import gymnasium as gym
import pytest

import vicbench
from vicbench.errors import ConfigError
from vicbench.policies import make_policy
from vicbench.rl import shipped_model_path

pytest.importorskip("stable_baselines3")


@pytest.fixture
def model_copy(tmp_path):
    zip_path = tmp_path / "model.zip"
    shutil.copy(shipped_model_path(), zip_path)
    shutil.copy(shipped_model_path().with_suffix(".json"), tmp_path / "model.json")
    return zip_path


def _edit(zip_path, change):
    meta_path = zip_path.with_suffix(".json")
    meta = json.loads(meta_path.read_text())
    change(meta)
    meta_path.write_text(json.dumps(meta))


def _env():
    return gym.make(vicbench.ENV_IDS["nominal"], max_episode_seconds=0.1)


def test_a_decision_period_of_zero_is_a_named_error_at_construction(model_copy):
    _edit(model_copy, lambda m: m["train_config"].update(decision_every=0))
    with pytest.raises(ConfigError, match=r"model\.json 'train_config' is not valid .*decision_every"):
        make_policy("RL", _env(), path=str(model_copy))


def test_a_zip_of_another_algorithm_is_named_as_such_not_as_bad_parameters(model_copy):
    _edit(model_copy, lambda m: m.update(algo="SAC"))  # the shipped zip is a PPO model
    with pytest.raises(ConfigError, match=r"cannot be loaded as a stable-baselines3 SAC model") as err:
        make_policy("RL", _env(), path=str(model_copy))
    assert "bad parameters" not in str(err.value)


def test_an_unknown_algorithm_in_model_json_is_a_named_error(model_copy):
    _edit(model_copy, lambda m: m.update(algo="DQN"))
    with pytest.raises(ConfigError, match=r"model\.json 'algo' must be one of"):
        make_policy("RL", _env(), path=str(model_copy))


def test_the_unchanged_copy_still_loads_and_acts(model_copy):
    env = _env()
    k = make_policy("RL", env, path=str(model_copy)).act(env.reset(seed=0)[0])
    assert k.shape == (3,)


def test_rl_residual_refuses_a_model_without_a_residual_base(model_copy):
    with pytest.raises(ConfigError, match=r"RL-residual: .* is not a residual model"):
        make_policy("RL-residual", _env(), path=str(model_copy))
