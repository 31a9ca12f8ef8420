"""The kernels' two tiers: interpreted (their own source under CPython) and compiled; the background compile.

Oracle: the compiled kernels. An episode whose kernels run interpreted for a while gives the compiled episode's
bits, every step and every array of its record; a cold cache in a fresh process gives a first step without
waiting for numba, and the same numbers.
"""

from __future__ import annotations

import ast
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
from vicbench.errors import ConfigError
from vicbench.kernels import interpreted, jit, tiers
from vicbench.policies import make_policy

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(autouse=True)
def _compiled_after(monkeypatch) -> None:
    monkeypatch.setattr(tiers, "_gave_up", False)  # a test's "did not finish" must not outlive it
    yield
    waiter = tiers._waiter
    if waiter is not None:
        waiter.join(60.0)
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


def test_the_waiter_switches_on_the_marker_or_on_the_compile_ending(tmp_path, monkeypatch, capsys) -> None:
    tiers.use_interpreted()
    timer = threading.Timer(0.3, lambda: (tmp_path / tiers.DONE_FILE).write_text("done\n"))
    timer.start()
    tiers._wait_for(tmp_path, None, limit=60.0)  # a forked child: no process to watch, the marker
    assert tiers.tier() == "compiled"
    assert capsys.readouterr().err == ""
    tiers.use_interpreted()
    failed = subprocess.Popen([sys.executable, "-c", "raise SystemExit(1)"])
    other = tmp_path / "other"
    other.mkdir()
    tiers._wait_for(other, failed, limit=60.0)  # the compile died without its marker
    assert tiers.tier() == "compiled" and failed.returncode == 1  # and it was reaped
    assert "did not finish" in capsys.readouterr().err
    tiers.use_interpreted()
    monkeypatch.setattr(tiers, "LOCK_GRACE_S", 0.2)
    tiers._wait_for(other, None, limit=60.0)  # nobody holds the lock, no marker: nobody compiles
    assert tiers.tier() == "compiled"
    assert "did not finish" in capsys.readouterr().err
    monkeypatch.setattr(jit, "CACHE_DIR", other)
    monkeypatch.setattr(jit, "cached", lambda *names: False)
    monkeypatch.setattr(jit, "_announced", True)
    monkeypatch.setenv("VICBENCH_COMPILE", "background")
    assert tiers.prepare(("env_tick.observe",)) == "foreground"  # gave up once: no second background compile
    assert not (other / tiers.LOG_FILE).exists()


def test_a_cold_process_watches_a_compile_that_another_process_runs(tmp_path, monkeypatch) -> None:
    import fcntl
    import os

    monkeypatch.setattr(jit, "CACHE_DIR", tmp_path)
    monkeypatch.setattr(jit, "cached", lambda *names: False)
    monkeypatch.setenv("VICBENCH_COMPILE", "background")
    monkeypatch.setattr(tiers, "LOCK_GRACE_S", 0.2)  # a failed assert below: the waiter ends at once
    fd = os.open(tmp_path / tiers.LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o644)
    fcntl.flock(fd, fcntl.LOCK_EX)  # as the other process's compile holds it
    try:
        assert tiers._compiling(tmp_path)
        assert tiers.prepare(("env_tick.observe",)) == "interpreted"
        assert not (tmp_path / tiers.LOG_FILE).exists()  # no compile of its own started
        (tmp_path / tiers.DONE_FILE).write_text("done\n")
    finally:
        os.close(fd)
    assert tiers.wait(60.0)
    assert not tiers._compiling(tmp_path)


def test_the_policy_is_read_from_the_environment_and_checked(monkeypatch) -> None:
    monkeypatch.setenv("VICBENCH_COMPILE", "background")
    assert tiers.policy() == "background"
    with tiers.foreground():
        assert tiers.policy() == "foreground"
    monkeypatch.setenv("VICBENCH_COMPILE", "later")
    with pytest.raises(ConfigError, match="VICBENCH_COMPILE: 'later' is not one of background, foreground"):
        tiers.policy()
    with pytest.raises(ConfigError, match="VICBENCH_COMPILE"):
        tiers.prepare(("env_tick.observe",))  # checked whatever the cache holds


def _kernel_functions() -> list[tuple[str, ast.FunctionDef]]:
    out = []
    for name in interpreted.MODULES:
        tree = ast.parse((ROOT / "vicbench" / "kernels" / f"{name}.py").read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef) and any(
                isinstance(d, ast.Name) and d.id == "kernel" for d in node.decorator_list
            ):
                out.append((f"{name}.{node.name}", node))
    return out


def test_the_kernels_use_no_operation_that_the_two_tiers_round_differently() -> None:
    """No ``**`` (numba: ``x * x`` for ``x ** 2``; CPython: ``pow``) and no NumPy ufunc for a transcendental
    function of a scalar (CPython runs NumPy's own loops, numba libm's); ``math`` runs libm in both."""
    functions = _kernel_functions()
    assert len(functions) > 40
    banned = {"sin", "cos", "tan", "exp", "log", "log1p", "expm1", "arctan2", "arctan", "arcsin", "arccos",
              "sinh", "cosh", "tanh", "power", "hypot", "cbrt"}  # fmt: skip
    found = []
    for name, fn in functions:
        for node in ast.walk(fn):
            if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow):
                found.append(f"{name}: ** at line {node.lineno}")
            if (
                isinstance(node, ast.Attribute)
                and isinstance(node.value, ast.Name)
                and node.value.id == "np"
                and node.attr in banned
            ):
                found.append(f"{name}: np.{node.attr} at line {node.lineno}")
    assert not found, found


@pytest.mark.parametrize("n", range(1, 11))
def test_the_round_robin_jacobi_is_lapack_and_the_same_bits_interpreted(n) -> None:
    from scipy.linalg import lapack

    from vicbench.kernels import linalg

    schedule = linalg._ROUND_ROBIN
    m = n + n % 2
    pairs = [tuple(int(x) for x in schedule[m, r, i]) for r in range(m - 1) for i in range(m // 2)]
    assert sorted(p for p in pairs if p[1] < n) == [(i, j) for i in range(n) for j in range(i + 1, n)]
    for r in range(m - 1):  # a round's pairs are disjoint
        used = [x for i in range(m // 2) for x in schedule[m, r, i]]
        assert len(set(used)) == m
    rng = np.random.default_rng(n)
    twin = interpreted.interpreted("linalg").symmetric_eigen
    for case in range(3):
        b = rng.normal(size=(n, n))
        a = b @ b.T + n * np.eye(n) if case < 2 else np.diag(np.repeat([1.0, 2.0], n)[:n])  # repeated eigenvalues
        w, v, work = np.empty(n), np.empty((n, n)), np.empty((n, n))
        linalg.symmetric_eigen(a, n, w, v, work)
        np.testing.assert_allclose(np.sort(w), lapack.dsyev(a)[0], rtol=1e-12, atol=1e-12 * np.abs(a).max())
        np.testing.assert_allclose((v * w) @ v.T, a, rtol=0, atol=1e-12 * np.abs(a).max())
        np.testing.assert_allclose(v.T @ v, np.eye(n), rtol=0, atol=1e-13)
        w2, v2, work2 = np.empty(n), np.empty((n, n)), np.empty((n, n))
        twin(a, n, w2, v2, work2)
        assert w2.tobytes() == w.tobytes() and v2.tobytes() == v.tobytes()
    with pytest.raises(ValueError, match="at most MAX_EIGEN"):
        linalg.symmetric_eigen(np.eye(11), 11, np.empty(11), np.empty((11, 11)), np.empty((11, 11)))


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
