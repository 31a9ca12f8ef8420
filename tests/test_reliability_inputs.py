"""Issue 10, items 4 and 8-12, and the fuzz tests: bad input is a clear vicbench error naming the field.

Real CLI (``vicbench.cli.main``), the real table-cleaning environment, real files; a subprocess
where the fault would end the interpreter (item 4).
"""

from __future__ import annotations

import dataclasses
import io
import math
import os
import re
import struct
import subprocess
import sys
import warnings
import zipfile
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_benchmark_fake_env import FakeCleaningEnv
from test_demo_format import make_demo

import vicbench
import vicbench.teaching
from vicbench.benchmark import SuiteConfig, load_suite
from vicbench.benchmark.suite import builtin_suite_path
from vicbench.cli import main
from vicbench.control.momentum_observer import MomentumObserver
from vicbench.envs.params import TableCleaningParams, resolve_params
from vicbench.envs.reference import default_reference_path
from vicbench.errors import ConfigError, DataFormatError, VicbenchError
from vicbench.learning import load_model
from vicbench.learning.demonstration import load_demo, save_demo
from vicbench.policies import make_policy

ENV_ID = "vicbench/TableCleaning-v0"


def _err_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("vicbench: error: "), err
    return err[0]


def _make(**kwargs: Any) -> gym.Env:
    kwargs.setdefault("max_episode_seconds", 0.03)
    return gym.make(ENV_ID, **kwargs)


@pytest.fixture(scope="module")
def env() -> gym.Env:
    e = _make()
    yield e
    e.close()


# -- item 4 -------------------------------------------------------------------------------------------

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


def test_item4_human_render_on_a_headless_machine_is_a_clear_error_not_a_dead_interpreter() -> None:
    done = subprocess.run(
        [sys.executable, "-c", HEADLESS_HUMAN], env=_headless_env(), capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert "ALIVE" in done.stdout
    assert "CLEAR ERROR: render_mode='human' needs a display" in done.stdout and "rgb_array" in done.stdout


def test_item4_gymnasium_check_env_passes_without_skip_render_check_on_a_headless_machine() -> None:
    done = subprocess.run(
        [sys.executable, "-c", CHECK_ENV], env=_headless_env(), capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    assert "MODES ['rgb_array']" in done.stdout and "CHECKED" in done.stdout


# -- item 8 -------------------------------------------------------------------------------------------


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
def test_item8_strings_where_numbers_or_bools_belong_are_type_errors_naming_the_field(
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


def test_item8_the_suite_and_disturbance_fields_are_type_checked_too() -> None:
    with pytest.raises(ConfigError, match="figures: expected a bool"):
        SuiteConfig.from_dict({"figures": "false"})
    with pytest.raises(ConfigError, match=r"TableLift\.amplitude: expected a number, got '0.1' \(str\)"):
        _make(disturbances=[{"type": "table_lift", "amplitude": "0.1"}])


# -- item 9 -------------------------------------------------------------------------------------------


def _observer_diverges(observer: MomentumObserver, q: np.ndarray, steps: int = 3000) -> bool:
    """Hold the robot still with zero torque: the residual must settle on gravity; does it blow up instead?"""
    qd = np.zeros_like(q)
    observer.reset(q, qd)
    for _ in range(steps):
        observer.update(q, qd, np.zeros(7), 1e-3)
        if not np.all(np.abs(observer.residual) < 1e8):
            return True
    return False


def test_item9_observer_gain_is_bounded_by_the_measured_discrete_stability_limit(env: gym.Env) -> None:
    base = env.unwrapped
    model, q = base.loop.controller.terms.model, base.loop.plant.q.copy()
    # Measure where the real observer diverges (bisection on the gain, 1 kHz).
    lo, hi = 1000.0, 4000.0
    assert not _observer_diverges(MomentumObserver(model, lo), q)
    assert _observer_diverges(MomentumObserver(model, hi), q)
    while hi - lo > 2.0:
        mid = 0.5 * (lo + hi)
        if _observer_diverges(MomentumObserver(model, mid), q):
            hi = mid
        else:
            lo = mid
    measured = 0.5 * (lo + hi)
    assert measured == pytest.approx(2.0 / 1e-3, rel=0.01), measured  # K_O dt < 2, as derived
    # The config accepts just below it and refuses at it, saying why.
    TableCleaningParams(observer_gain=1999.0)
    with pytest.raises(ConfigError, match=r"observer_gain: 2000.0 is outside .*stable only for K_O dt < 2"):
        TableCleaningParams(observer_gain=2000.0)
    with pytest.raises(ConfigError, match=r"observer_gain < 2 / scene.timestep = 2000 at scene.timestep = 0.001"):
        resolve_params({"observer_gain": 5000.0})


# -- item 10 ------------------------------------------------------------------------------------------


def test_item10_out_naming_an_existing_file_is_an_error_for_run_teach_and_learn(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    a_file = tmp_path / "taken"
    a_file.write_text("mine")
    assert main(["run", "--out", str(a_file), "--no-progress"]) == 2
    assert "is an existing file" in _err_line(capsys)
    assert main(["teach", "--out", str(a_file)]) == 2
    assert "is an existing file" in _err_line(capsys)
    assert main(["run", "--out", str(a_file / "sub"), "--no-progress"]) == 2
    assert "is a file, not a folder" in _err_line(capsys)
    assert main(["teach", "--out", str(a_file / "sub")]) == 2
    assert "is a file" in _err_line(capsys)
    demos = tmp_path / "demos"
    demos.mkdir()
    assert main(["learn", str(demos), "--out", str(tmp_path)]) == 2
    assert "--out" in _err_line(capsys)
    assert main(["learn", str(a_file), "--out", str(tmp_path / "m.npz")]) == 2
    assert "demonstration directory not found" in _err_line(capsys)
    assert a_file.read_text() == "mine"


def test_item10_non_utf8_yaml_is_an_error_naming_the_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "latin1.yaml"
    bad.write_bytes("name: caf\xe9\n".encode("latin-1"))
    assert main(["run", "--suite", str(bad), "--out", str(tmp_path / "r")]) == 2
    assert "latin1.yaml" in _err_line(capsys)
    with pytest.raises(ConfigError, match=r"latin1\.yaml: not UTF-8"):
        resolve_params(bad)
    demos = tmp_path / "demos"
    demos.mkdir()
    assert main(["learn", str(demos), "--out", str(tmp_path / "m.npz"), "--config", str(bad)]) == 2
    assert "latin1.yaml" in _err_line(capsys)


@pytest.mark.parametrize("seeds", ["100000000000000000000000", "1000000000", "0,99999999999999999999999"])
def test_item10_absurd_seed_counts_are_errors_before_anything_is_built(
    seeds: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["run", "--seeds", seeds, "--out", str(tmp_path / "r"), "--no-progress"]) == 2
    assert "seeds" in _err_line(capsys)
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize(
    "action", ["500", "abc", {"k": 500.0}, 1 + 2j, [1 + 0j] * 3, 10**400, [10**400] * 3, [None] * 3, [True] * 3]
)
def test_item10_non_numeric_actions_are_errors_naming_the_action(env: gym.Env, action: Any) -> None:
    env.reset(seed=0)
    with pytest.raises(ConfigError, match="action: expected"):
        env.step(action)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"disturbances": ["table_lift"]}, r"disturbances\[0\]: expected a TableLift"),
        ({"disturbances": [None]}, r"disturbances\[0\]: expected a TableLift"),
        ({"disturbances": 5}, r"disturbances: expected a list"),
        ({"params": {"qp": 5}}, r"TableCleaningParams.qp: expected a StiffnessQPParams"),
        ({"reference": 5}, r"reference: expected a model file path"),
        ({"max_episode_seconds": "5"}, r"max_episode_seconds: expected a number, got '5' \(str\)"),
        ({"params": {"qp.x0": 1e200}}, r"x0: 1e\+200 is outside the allowed range"),
        ({"render_size": (0, 10)}, r"render_size: expected \(height, width\)"),
    ],
)
def test_item10_bad_env_kwargs_are_errors_naming_the_field(kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        gym.make(ENV_ID, **kwargs)


def _npy(header: str, data: bytes) -> bytes:
    text = header + " " * ((64 - (10 + len(header) + 1) % 64) % 64) + "\n"
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(text)) + text.encode("latin-1") + data


def _replace_member(path: Path, name: str, blob: bytes) -> None:
    with zipfile.ZipFile(path) as z:
        members = {i.filename: z.read(i) for i in z.infolist()}
    members[name] = blob
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for k, v in members.items():
            z.writestr(k, v)
    path.write_bytes(buf.getvalue())


@pytest.mark.parametrize(
    "header",
    [
        "{'descr': 'zz9', 'fortran_order': False, 'shape': (500,), }",
        "{'descr': '<f8', 'fortran_order': False, 'shape': (500,",
        "{'descr': '<f8', 'fortran_order': False, 'shape': (-5,), }",
    ],
)
def test_item10_a_demo_with_a_damaged_npy_header_is_a_data_format_error(tmp_path: Path, header: str) -> None:
    path = save_demo(make_demo(), tmp_path / "demo_000.npz")
    _replace_member(path, "t.npy", _npy(header, np.zeros(500).tobytes()))
    with pytest.raises(DataFormatError, match=r"demo_000.npz: field 't'"):
        load_demo(path)


def test_item10_a_model_whose_header_claims_1e12_elements_is_an_error_not_a_memory_error(tmp_path: Path) -> None:
    path = tmp_path / "model.npz"
    path.write_bytes(default_reference_path().read_bytes())
    _replace_member(path, "means.npy", _npy("{'descr': '<f8', 'fortran_order': False, 'shape': (10**12,), }", b""))
    with pytest.raises(DataFormatError, match=r"model.npz: field 'means'"):
        load_model(path)
    _replace_member(
        path, "means.npy", _npy("{'descr': '<f8', 'fortran_order': False, 'shape': (1000000000000,), }", b"")
    )
    with pytest.raises(DataFormatError, match=r"header claims shape \(1000000000000,\)"):
        load_model(path)


# -- item 11 ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["file", "folder"])
def test_item11_a_default_file_or_folder_in_the_cwd_does_not_shadow_the_builtin_suite(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, kind: str
) -> None:
    monkeypatch.chdir(tmp_path)
    if kind == "file":
        (tmp_path / "default").write_text("not: a suite\n")
    else:
        (tmp_path / "default").mkdir()
    assert load_suite("default") == load_suite(builtin_suite_path("default"))


def test_item11_an_empty_suite_file_is_an_error_not_other_defaults(tmp_path: Path) -> None:
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    with pytest.raises(ConfigError, match=r"empty\.yaml.*the file is empty"):
        load_suite(empty)


def test_item11_disturbances_that_cannot_act_as_written_warn() -> None:
    with pytest.warns(UserWarning, match="'late' starts at t = 3000 s, after the task ends .* never fires"):
        _make(disturbances=[{"type": "table_lift", "name": "late", "at": 3000}], max_episode_seconds=None)
    with pytest.warns(UserWarning, match=r"TableShake.duration: 0 s .* runs one whole cycle, 1.25 s"):
        _make(disturbances=[{"type": "table_shake", "at": 0.01, "duration": 0}])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gym.make("vicbench/TableCleaningDisturbed-v0", max_episode_seconds=2.0)  # the paper's program, cut: no warning


def test_item11_teach_checks_out_before_simulating(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    def must_not_run(*args: Any, **kwargs: Any) -> None:
        raise AssertionError("teach simulated before checking --out")

    monkeypatch.setattr(vicbench.teaching, "teach", must_not_run)
    demos = tmp_path / "demos"
    save_demo(make_demo(), demos / "demo_000.npz")
    assert main(["teach", "--out", str(demos)]) == 2
    assert "already holds 1 demonstration" in _err_line(capsys)


def test_item11_run_folder_files_have_the_same_mode_as_learning_files(tmp_path: Path) -> None:
    from test_benchmark_fake_env import fake_env_ids

    from vicbench.benchmark import PolicySpec, run_suite
    from vicbench.learning import save_model

    old = os.umask(0o022)
    try:
        suite = SuiteConfig(policies=(PolicySpec("LS"),), conditions=("nominal",), seeds=(0,),
                            env_ids=fake_env_ids(), figures=False)  # fmt: skip
        run_suite(suite, tmp_path / "run", progress=False)
        save_model(load_model(default_reference_path()), tmp_path / "model.npz")
    finally:
        os.umask(old)
    learned = (tmp_path / "model.npz").stat().st_mode & 0o777
    assert learned == 0o644
    written = [p for p in (tmp_path / "run").rglob("*") if p.is_file() and p.name != ".vicbench.lock"]
    assert written and {p.stat().st_mode & 0o777 for p in written} == {learned}


# -- item 12 ------------------------------------------------------------------------------------------


def test_item12_sb3_loads_only_the_named_file_and_warns_that_models_are_pickles(tmp_path: Path) -> None:
    env = FakeCleaningEnv()
    (tmp_path / "agent.zip").write_bytes(b"PK not really a model")
    with pytest.raises(
        ConfigError,
        match=r"no stable-baselines3 model at .*agent': not an existing file .*runs code stored in the file",
    ):
        make_policy("SB3", env, path=str(tmp_path / "agent"))  # agent.zip exists, but was not named
    with pytest.raises(ConfigError, match=r"params\.path must name the model file.*load only model files you trust"):
        make_policy("SB3", env)
    with pytest.raises(VicbenchError, match=r"loading .*agent\.zip. failed .*runs code stored in the file"):
        make_policy("SB3", env, path=str(tmp_path / "agent.zip"))
    doc = (Path(__file__).parents[1] / "docs/policies.md").read_text(encoding="utf-8")
    assert "zip of pickles" in doc and "runs code stored in it" in doc


# -- fuzz ---------------------------------------------------------------------------------------------

_finite = st.floats(allow_nan=False, allow_infinity=False)
_junk = st.one_of(
    st.none(),
    st.booleans(),
    st.text(max_size=5),
    st.integers(min_value=-(10**400), max_value=10**400),
    st.floats(),
    st.complex_numbers(),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
    st.lists(st.floats(), max_size=4),
    st.lists(st.text(max_size=2), min_size=3, max_size=3),
)
_good_action = st.lists(_finite, min_size=3, max_size=3)
_action = st.one_of(_good_action, _good_action, _good_action, _junk)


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
SUITE_KEYS = [f.name for f in dataclasses.fields(SuiteConfig)]


@settings(max_examples=300, deadline=None)
@given(overrides=st.dictionaries(st.sampled_from(PARAM_KEYS), _junk, min_size=1, max_size=3))
def test_fuzz_malformed_env_params_fail_with_a_vicbench_error_naming_a_field(overrides: dict[str, Any]) -> None:
    try:
        resolve_params(overrides)
    except VicbenchError as exc:
        message = str(exc)
        named = [k for k in overrides if k.rpartition(".")[2] in message or k.partition(".")[0] in message]
        assert named, f"{message!r} names none of {sorted(overrides)}"


@settings(max_examples=300, deadline=None)
@given(values=st.dictionaries(st.sampled_from(SUITE_KEYS), _junk, min_size=1, max_size=3))
def test_fuzz_malformed_suites_fail_with_a_vicbench_error_naming_a_field(values: dict[str, Any]) -> None:
    try:
        SuiteConfig.from_dict(values)
    except VicbenchError as exc:
        message = str(exc)
        assert any(k in message for k in values), f"{message!r} names none of {sorted(values)}"
