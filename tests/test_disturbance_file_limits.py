"""A disturbance program is capped: a file or list of thousands of entries is refused before it is built."""

from __future__ import annotations

import gymnasium as gym
import pytest

import vicbench
from vicbench.envs.disturbances import MAX_DISTURBANCE_FILE_BYTES, MAX_DISTURBANCES, load_disturbances
from vicbench.errors import ConfigError


def _program(n: int) -> str:
    return "disturbances:\n" + "".join(f"  - {{type: table_lift, phase: {i % 6}}}\n" for i in range(n))


def test_a_disturbance_file_over_the_cap_is_refused_naming_the_count(tmp_path):
    ok = tmp_path / "ok.yaml"
    ok.write_text(_program(MAX_DISTURBANCES))
    assert len(load_disturbances(ok)) == MAX_DISTURBANCES
    many = tmp_path / "many.yaml"
    many.write_text(_program(2000))
    with pytest.raises(ConfigError, match=rf"many\.yaml: 2000 disturbances, more than the {MAX_DISTURBANCES}"):
        load_disturbances(many)


def test_an_env_given_a_huge_disturbance_file_or_list_refuses_it(tmp_path):
    many = tmp_path / "many.yaml"
    many.write_text(_program(2000))
    with pytest.raises(ConfigError, match=r"2000 disturbances"):
        gym.make(vicbench.ENV_IDS["disturbed"], disturbances=str(many))
    with pytest.raises(ConfigError, match=r"disturbances: 2000 disturbances"):
        gym.make(vicbench.ENV_IDS["disturbed"], disturbances=[{"type": "table_lift", "phase": 0}] * 2000)


def test_a_disturbance_file_over_the_byte_cap_is_refused_unparsed(tmp_path):
    huge = tmp_path / "huge.yaml"
    huge.write_text("# padding\n" * (MAX_DISTURBANCE_FILE_BYTES // 10 + 1) + _program(1))
    with pytest.raises(ConfigError, match=rf"huge\.yaml: larger than {MAX_DISTURBANCE_FILE_BYTES} bytes"):
        load_disturbances(huge)
