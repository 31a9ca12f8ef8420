"""The kernels' two tiers: interpreted (their own source under CPython) and compiled; the background compile.

Oracle: the compiled kernels. An episode whose kernels run interpreted for a while gives the compiled episode's
bits, every step and every array of its record; a cold cache in a fresh process gives a first step without
waiting for numba, and the same numbers.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
import types
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from numba.core.dispatcher import Dispatcher

import vicbench
from vicbench.kernels import interpreted, jit, tiers
from vicbench.policies import make_policy

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(autouse=True)
def _compiled_after() -> None:
    yield
    tiers.use_compiled()


def test_every_kernel_has_an_interpreted_twin_running_its_own_source() -> None:
    import importlib

    count = 0
    for name in interpreted.MODULES:
        module = importlib.import_module(f"vicbench.kernels.{name}")
        twin = interpreted.interpreted(name)
        for key, value in vars(module).items():
            if isinstance(value, Dispatcher) and value.py_func.__module__ == module.__name__:
                fn = getattr(twin, key)
                assert isinstance(fn, types.FunctionType), key
                assert fn.__code__ is value.py_func.__code__, key  # the same source, not a copy
                count += 1
    assert count > 40


def test_the_facades_follow_the_tier() -> None:
    from vicbench.kernels import env_tick

    facade = tiers.kernels("env_tick")
    assert facade.run_packed is env_tick.run_packed and facade.R_SIZE == env_tick.R_SIZE
    tiers.use_interpreted()
    assert tiers.tier() == "interpreted"
    assert isinstance(facade.run_packed, types.FunctionType) and facade.R_SIZE == env_tick.R_SIZE
    tiers.use_compiled()
    assert facade.run_packed is env_tick.run_packed
    with pytest.raises(ValueError, match="'nope' is not a kernel module"):
        tiers.kernels("nope")


def _episode(switch: tuple[int, int] | None, seconds: float) -> tuple[list, dict]:
    """OS on the paper's disturbed program, seed 0; kernels interpreted on steps [a, b) of ``switch``."""
    env = gym.make(vicbench.ENV_IDS["disturbed"], max_episode_seconds=seconds)
    policy = make_policy("OS", env)
    obs, _ = env.reset(seed=0)
    policy.reset(0)
    steps, i, done = [], 0, False
    while not done:
        if switch is not None and i == switch[0]:
            tiers.use_interpreted()
        if switch is not None and i == switch[1]:
            tiers.use_compiled()
        obs, reward, term, trunc, info = env.step(policy.act(obs))
        steps.append(({k: v.tobytes() for k, v in obs.items()}, reward, term, trunc, repr(sorted(info.items()))))
        done, i = term or trunc, i + 1
    tiers.use_compiled()
    record = env.unwrapped.episode_record()
    arrays = {k: v.tobytes() for k, v in vars(record).items() if isinstance(v, np.ndarray)}
    env.close()
    return steps, arrays


def test_an_episode_interpreted_for_a_while_is_the_compiled_episode_bit_for_bit() -> None:
    """Steps 1350-1700: the pad lands on the table (step ~1490, the plastic touch-down) and the slow lift
    starts (1.615 s: its ticks on the per-tick path), with the OS policy's exact QP interpreted too."""
    compiled = _episode(None, 1.8)
    mixed = _episode((1350, 1700), 1.8)
    assert len(mixed[0]) == len(compiled[0]) == 1800
    for i, (a, b) in enumerate(zip(compiled[0], mixed[0], strict=True)):
        assert a == b, f"step {i} differs"
    assert mixed[1].keys() == compiled[1].keys()
    for key in compiled[1]:
        assert mixed[1][key] == compiled[1][key], key


def test_the_waiter_switches_on_the_marker_or_on_the_compile_ending(tmp_path, capsys) -> None:
    tiers.use_interpreted()
    timer = threading.Timer(0.3, lambda: (tmp_path / tiers.DONE_FILE).write_text("done\n"))
    timer.start()
    tiers._wait_for(tmp_path, None)  # a forked child: no process to watch, only the marker
    assert tiers.tier() == "compiled"
    assert capsys.readouterr().err == ""
    tiers.use_interpreted()
    failed = subprocess.Popen([sys.executable, "-c", "raise SystemExit(1)"])
    tiers._wait_for(tmp_path / "other", failed)  # the compile died without its marker
    assert tiers.tier() == "compiled"
    assert "did not finish" in capsys.readouterr().err


def test_the_policy_is_read_from_the_environment_and_checked(monkeypatch) -> None:
    monkeypatch.setenv("VICBENCH_COMPILE", "background")
    assert tiers.policy() == "background"
    with tiers.foreground():
        assert tiers.policy() == "foreground"
    monkeypatch.setenv("VICBENCH_COMPILE", "later")
    with pytest.raises(ValueError, match="VICBENCH_COMPILE: 'later' is not one of background, foreground"):
        tiers.policy()


def test_a_warm_cache_or_the_foreground_policy_never_starts_a_background_compile(tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(jit, "CACHE_DIR", tmp_path)
    monkeypatch.setattr(jit, "_announced", True)
    monkeypatch.setenv("VICBENCH_COMPILE", "background")
    monkeypatch.setattr(jit, "cached", lambda *names: True)
    assert tiers.prepare(("env_tick.observe",)) == "compiled"
    monkeypatch.setattr(jit, "cached", lambda *names: False)
    monkeypatch.setenv("VICBENCH_COMPILE", "foreground")
    assert tiers.prepare(("env_tick.observe",)) == "foreground"
    assert not (tmp_path / tiers.LOG_FILE).exists() and tiers.tier() == "compiled"


_COLD = """
import json, sys, time
t0 = time.perf_counter()
import gymnasium as gym, numpy as np, vicbench
from vicbench.kernels import tiers
env = gym.make(vicbench.ENV_IDS["nominal"], max_episode_seconds=6.0)
k = env.unwrapped.action_space.low.copy()
def episode(first_step=None):
    env.reset(seed=0)
    rows, tiers_seen, done = [], [], False
    while not done:
        obs, r, term, trunc, _ = env.step(k)
        if first_step is not None and not rows:
            first_step.append(time.perf_counter() - t0)
        rows.append(obs["force_est"].tolist() + obs["pos"].tolist())
        tiers_seen.append(tiers.tier())
        done = term or trunc
    return rows, tiers_seen
first = []
a, seen = episode(first)
tiers.wait(600)
b, seen_b = episode()
print(json.dumps({"first": first[0], "seen": seen, "seen_b": seen_b, "a": a, "b": b}))
"""


def test_a_cold_cache_runs_interpreted_until_the_background_compile_ends(tmp_path) -> None:
    """A fresh process on an empty kernel cache (default policy): the first step comes before numba has
    compiled anything, the kernels switch to compiled when the background compile ends, the forces of the
    whole episode are the compiled ones, and the cache is complete (the marker, every env kernel)."""
    # this process's environment (OPENBLAS_CORETYPE, for one, changes NumPy's bits), a new cache, the default policy
    env = dict(os.environ, PYTHONPATH=str(ROOT), NUMBA_CACHE_DIR=str(tmp_path), VICBENCH_COMPILE="background")
    t0 = time.perf_counter()
    run = subprocess.run(
        [sys.executable, "-c", _COLD], cwd=ROOT, env=env, capture_output=True, text=True, check=True, timeout=600
    )
    wall = time.perf_counter() - t0
    got = json.loads(run.stdout.strip().splitlines()[-1])
    assert "compiling kernels in the background" in run.stderr
    assert got["seen"][0] == "interpreted" and set(got["seen_b"]) == {"compiled"}
    assert got["first"] < wall / 4  # not behind the compile (no wall-clock threshold: a ratio of this run)
    cache = next(tmp_path.glob("vicbench-kernels-*"))
    assert (cache / tiers.DONE_FILE).is_file()
    env_c = gym.make(vicbench.ENV_IDS["nominal"], max_episode_seconds=6.0)
    env_c.reset(seed=0)
    k = env_c.unwrapped.action_space.low.copy()
    expected, done = [], False
    while not done:
        obs, _r, term, trunc, _ = env_c.step(k)
        expected.append(obs["force_est"].tolist() + obs["pos"].tolist())
        done = term or trunc
    assert got["a"] == expected  # interpreted, then (if the compile ended in it) compiled
    assert got["b"] == expected
    check = (
        "from vicbench.kernels import jit\nfrom vicbench.envs.table_cleaning import ENV_KERNELS\n"
        "print([n for n in ENV_KERNELS if not jit.cached(n)])\n"
    )
    left = subprocess.run([sys.executable, "-c", check], cwd=ROOT, env=env, capture_output=True, text=True, check=True)
    assert left.stdout.strip() == "[]"


def test_the_warm_up_command_returns_at_once_on_a_complete_cache_and_without_one(tmp_path, monkeypatch, capsys):
    from vicbench.benchmark import warmup

    monkeypatch.setattr(jit, "CACHE_DIR", tmp_path)
    (tmp_path / tiers.DONE_FILE).write_text("done\n")

    def compile_again() -> float:
        raise AssertionError("compiled although the cache is complete")

    monkeypatch.setattr(warmup, "compile_env_kernels", compile_again)
    assert warmup.main(["--background"]) == 0  # another process compiled everything: nothing to do
    assert (tmp_path / tiers.LOCK_FILE).is_file()
    monkeypatch.setattr(jit, "CACHE_DIR", None)
    assert warmup.main([]) == 0
    assert "no writable kernel cache" in capsys.readouterr().err
