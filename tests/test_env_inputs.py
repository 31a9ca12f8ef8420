"""Bad input to the table-cleaning environment is a clear vicbench error naming the field.

The real environment; a subprocess where the fault would end the interpreter (rendering without a display).
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import subprocess
import sys
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import yaml
from helpers import JUNK
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vicbench.envs.params import TableCleaningParams, resolve_params
from vicbench.errors import ConfigError, VicbenchError

ENV_ID = "vicbench/TableCleaning-v0"


def _make(**kwargs: Any) -> gym.Env:
    kwargs.setdefault("max_episode_seconds", 0.03)
    return gym.make(ENV_ID, **kwargs)


@pytest.fixture(scope="module")
def env() -> gym.Env:
    e = _make()
    yield e
    e.close()


HEADLESS_HUMAN = """
import gymnasium as gym
import vicbench
from vicbench.errors import ConfigError
try:
    env = gym.make("vicbench/TableCleaning-v0", render_mode="human", max_episode_seconds=0.02)
    env.reset(seed=0)
    env.render()
except ConfigError as exc:
    print("CLEAR ERROR:", exc)
print("ALIVE")
"""


CHECK_ENV = """
import gymnasium as gym
from gymnasium.utils.env_checker import check_env
import vicbench
env = gym.make("vicbench/TableCleaning-v0", max_episode_seconds=0.05)
print("MODES", env.unwrapped.metadata["render_modes"])
check_env(env.unwrapped)
print("CHECKED")
"""


def _headless_env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env.setdefault("MUJOCO_GL", "egl")
    return env


def test_human_render_on_a_headless_machine_is_a_clear_error_not_a_dead_interpreter() -> None:
    done = subprocess.run(
        [sys.executable, "-c", HEADLESS_HUMAN], env=_headless_env(), capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert "ALIVE" in done.stdout
    assert "CLEAR ERROR: render_mode='human' needs a display" in done.stdout and "rgb_array" in done.stdout


def test_gymnasium_check_env_passes_without_skip_render_check_on_a_headless_machine() -> None:
    done = subprocess.run(
        [sys.executable, "-c", CHECK_ENV], env=_headless_env(), capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    assert "MODES ['rgb_array']" in done.stdout and "CHECKED" in done.stdout


@pytest.mark.parametrize(
    ("field", "value", "expected"),
    [
        ("wipe_force", "5", "expected a number"),
        ("torque_noise", "0.02", "expected a number"),
        ("table_height_jitter", "0.003", "expected a number"),
        ("end_hold", "0.5", "expected a number"),
        ("randomize_disturbances", "false", "expected a bool"),
        ("randomize_disturbances", 0, "expected a bool"),
        ("decision_every", 2.0, "expected an integer"),
        ("safety_signal", 1, "expected a string"),
        ("reward.force", "1", "expected a number"),
        ("qp.k_min", ["200", 200, 200], "expected a number"),
        ("controller.compensate_coriolis", "no", "expected a bool"),
        ("scene.timestep", "0.001", "expected a number"),
    ],
)
def test_strings_where_numbers_or_bools_belong_are_type_errors_naming_the_field(
    field: str, value: Any, expected: str, tmp_path: Path
) -> None:
    leaf = field.rpartition(".")[2]
    pattern = rf"\.{leaf}(\[0\])?: {re.escape(expected)}[^,]*, got"
    with pytest.raises(ConfigError, match=pattern) as dict_err:
        resolve_params({field: value})
    # the same from a YAML file
    doc: dict[str, Any] = {}
    node = doc
    *heads, last = field.split(".")
    for h in heads:
        node = node.setdefault(h, {})
    node[last] = value
    path = tmp_path / "p.yaml"
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(ConfigError, match=pattern) as yaml_err:
        resolve_params(path)
    offending = repr(value[0] if isinstance(value, list) else value)
    assert offending in str(dict_err.value) and offending in str(yaml_err.value)


def test_the_disturbance_fields_are_type_checked_too() -> None:
    with pytest.raises(ConfigError, match=r"TableLift\.amplitude: expected a number, got '0.1' \(str\)"):
        _make(disturbances=[{"type": "table_lift", "amplitude": "0.1"}])


@pytest.mark.parametrize(
    "action", ["500", "abc", {"k": 500.0}, 1 + 2j, [1 + 0j] * 3, 10**400, [10**400] * 3, [None] * 3, [True] * 3]
)
def test_non_numeric_actions_are_errors_naming_the_action(env: gym.Env, action: Any) -> None:
    env.reset(seed=0)
    with pytest.raises(ConfigError, match="action: expected"):
        env.step(action)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"disturbances": ["table_lift"]}, r"disturbances\[0\]: no paper disturbance 'table_lift'; names: 1_slow_lift"),
        ({"disturbances": [None]}, r"disturbances\[0\]: expected a TableLift"),
        ({"disturbances": 5}, r"disturbances: expected a list"),
        ({"params": {"qp": 5}}, r"TableCleaningParams.qp: expected a StiffnessQPParams"),
        ({"reference": 5}, r"reference: expected a model file path"),
        ({"max_episode_seconds": "5"}, r"max_episode_seconds: expected a number, got '5' \(str\)"),
        ({"params": {"qp.x0": 1e200}}, r"x0: 1e\+200 is outside the allowed range"),
        ({"render_size": (0, 10)}, r"render_size: expected \(height, width\)"),
    ],
)
def test_bad_env_kwargs_are_errors_naming_the_field(kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        gym.make(ENV_ID, **kwargs)


def test_disturbances_that_cannot_act_as_written_warn() -> None:
    with pytest.warns(UserWarning, match="'late' starts at t = 3000 s, after the task ends .* never fires"):
        _make(disturbances=[{"type": "table_lift", "name": "late", "at": 3000}], max_episode_seconds=None)
    with pytest.warns(UserWarning, match=r"TableShake.duration: 0 s .* runs one whole cycle, 1.25 s"):
        _make(disturbances=[{"type": "table_shake", "at": 0.01, "duration": 0}])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gym.make("vicbench/TableCleaningDisturbed-v0", max_episode_seconds=2.0)  # the paper's program, cut: no warning


_finite = st.floats(allow_nan=False, allow_infinity=False)


_good_action = st.lists(_finite, min_size=3, max_size=3)


_action = st.one_of(_good_action, _good_action, _good_action, JUNK)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(actions=st.lists(_action, min_size=1, max_size=15), seed=st.integers(0, 3))
def test_fuzz_random_action_sequences_fail_only_with_vicbench_errors_and_stay_finite(
    env: gym.Env, actions: list[Any], seed: int
) -> None:
    obs, _ = env.reset(seed=seed)
    for action in actions:
        try:
            obs, reward, terminated, truncated, _ = env.step(action)
        except VicbenchError as exc:
            assert "action" in str(exc), exc
            continue
        assert all(np.all(np.isfinite(v)) for v in obs.values()), obs
        assert math.isfinite(reward)
        if terminated or truncated:
            obs, _ = env.reset(seed=seed)


def _param_fields(cls: type, prefix: str = "") -> list[str]:
    out = []
    for f in dataclasses.fields(cls):
        tp = cls.__dataclass_fields__[f.name].default_factory if f.default_factory is not dataclasses.MISSING else None
        sub = tp() if callable(tp) else None
        if sub is not None and dataclasses.is_dataclass(sub):
            out += _param_fields(type(sub), f"{prefix}{f.name}.")
        else:
            out.append(prefix + f.name)
    return out


PARAM_KEYS = _param_fields(TableCleaningParams)


@settings(max_examples=300, deadline=None)
@given(overrides=st.dictionaries(st.sampled_from(PARAM_KEYS), JUNK, min_size=1, max_size=3))
def test_fuzz_malformed_env_params_fail_with_a_vicbench_error_naming_a_field(overrides: dict[str, Any]) -> None:
    try:
        resolve_params(overrides)
    except VicbenchError as exc:
        message = str(exc)
        named = [k for k in overrides if k.rpartition(".")[2] in message or k.partition(".")[0] in message]
        assert named, f"{message!r} names none of {sorted(overrides)}"
