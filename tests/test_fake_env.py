"""The fake table-cleaning environment (``tests/fakes/cleaning_env.py``) keeps the real contract."""

from __future__ import annotations

import gymnasium as gym
import pytest
from fakes.cleaning_env import DISTURBED_ID, NOMINAL_ID


@pytest.mark.filterwarnings("ignore:.*Box (action|observation) space:UserWarning")
@pytest.mark.parametrize("env_id", [NOMINAL_ID, DISTURBED_ID])
def test_fake_env_passes_gymnasium_checker(env_id: str) -> None:
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)


def test_fake_env_episode_produces_a_record() -> None:
    env = gym.make(DISTURBED_ID)
    env.reset(seed=1)
    done, steps = False, 0
    while not done:
        _, _, term, trunc, info = env.step(env.unwrapped.params.qp.k_max_array)
        done = term or trunc
        steps += 1
    rec = env.unwrapped.episode_record()
    assert rec.safety_stop and info["safety_stop"]  # HS on the lifted table exceeds F_max
    assert 0 < rec.steps < env.unwrapped.n_ticks
