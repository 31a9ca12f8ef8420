"""``load_dm_control``: a bad seed or condition is a named error, not a numpy or hashing traceback."""

from __future__ import annotations

import numpy as np
import pytest

from vicbench.envs.dm_control_env import load_dm_control
from vicbench.errors import ConfigError


@pytest.mark.parametrize("seed", [-1, 2**70, 1.5, "3", True])
def test_a_bad_seed_is_a_named_error(seed):
    with pytest.raises(ConfigError, match=r"seed: expected None or an integer in \[0, 2\*\*32 - 1\]"):
        load_dm_control("nominal", seed=seed, max_episode_seconds=0.1)


@pytest.mark.parametrize("condition", [["nominal"], None, 3, "storm"])
def test_a_bad_condition_is_a_named_error(condition):
    with pytest.raises(ConfigError, match=r"condition: expected one of"):
        load_dm_control(condition, seed=0, max_episode_seconds=0.1)


@pytest.mark.parametrize("seed", [None, 0, 2**32 - 1, np.int64(7), np.random.RandomState(3)])
def test_valid_seeds_still_build_the_environment(seed):
    env = load_dm_control("nominal", seed=seed, max_episode_seconds=0.1)
    assert env.reset().observation["tank_energy"].shape == (1,)
