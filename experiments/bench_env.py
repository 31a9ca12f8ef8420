"""Cost of whole episodes against raw ``mujoco.mj_step`` on the same trajectory, and the start-up times.

Episodes (seed 0, ``gym.make``, the nominal condition, the whole task unless ``--seconds``):

* ``env_step``: ``env.step(k)`` at constant k = k_min, ``decision_every = 1``;
* ``os_step``: ``env.step(policy.act(obs))`` with the paper's OS policy (exact QP), ``decision_every = 1``;
* ``decision20``: ``env.step(k)`` at constant k with ``decision_every = 20`` (the RL setting), per tick.

Each episode is cut into blocks of ``--block`` ticks. Before a block the environment's ``MjData`` is copied;
the block's env steps are timed; then raw ``mujoco.mj_step`` is timed for as many ticks from that copy (the
same contact state, the controls held). Both are summed over the episode and the figure is their ratio:
the raw step's cost changes with the contact state (sliding contact costs several times free motion), so
only the same trajectory gives a fair reference. Load from other processes hits both alike within a block.

Start-up (fresh processes): ``import vicbench`` + ``gym.make`` + ``reset`` + the first ``step``, with the
kernel cache warm (``first_step_warm_s``, the median of ``--startup-repeats`` runs) and empty
(``first_step_cold_s``, a new ``NUMBA_CACHE_DIR``, the default ``VICBENCH_COMPILE=background``: the kernels
compile in a background process and run interpreted meanwhile, ``first_step_cold_tier`` says which ran the
first step, ``cold_compiled_after_s`` when that process ran compiled ones; ``first_step_cold_foreground_s``:
the same with numba compiling in the process at the first step), and ``vicbench teach`` + ``vicbench learn`` as
in a fresh install (``teach_learn_s``: empty kernel cache, 3 demonstrations; ``--skip-teach`` leaves it out).

For scale, ``null_step_us``: a Gymnasium step of the same observation (14 views of a fresh buffer) and info
(15 keys) with no simulation behind it, through the wrappers ``gym.make`` adds, and ``null_step_ratio``, that
against the ``env_step`` episode's raw ``mj_step``: the part of ``env_step_ratio`` the interface itself costs.

Prints the machine (CPU model, cores) and ``os.getloadavg()`` before and after, a table with the goals, and
ends with ``RESULT {json}`` (``env_step_ratio``, ``os_step_ratio``, ``decision20_per_tick_ratio``, their
``*_us`` per tick and ``*_mj_step_us``, ``first_step_warm_s``, ``first_step_cold_s`` (and ``_tier``,
``_foreground_s``), ``cold_compiled_after_s``, ``teach_learn_s``,
``null_step_us``, ``null_step_ratio``, ``loadavg_start``/``loadavg_end``).
Absolute microseconds depend on the machine and its load: read the ratios.

    python experiments/bench_env.py [--block 200] [--seconds S] [--skip-teach] [--skip-startup]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

import vicbench
from vicbench.kernels.env_tick import OBS_LAYOUT as _OBS_LAYOUT
from vicbench.kernels.env_tick import OBS_SIZE as _OBS_SIZE
from vicbench.policies import make_policy

GOALS = {
    "env_step_ratio": ("env.step, constant k, whole nominal episode", "<= 4x"),
    "os_step_ratio": ("OS act + env.step, whole nominal episode", "<= 5x"),
    "decision20_per_tick_ratio": ("decision_every=20, whole episode, per tick", "<= 2x"),
    "first_step_warm_s": ("import + make + reset + first step, warm cache", "<= 1.5 s"),
    "first_step_cold_s": ("the same, empty kernel cache (compiled in the background)", "<= 10 s"),
    "teach_learn_s": ("vicbench teach + learn, fresh install", "< 60 s"),
}
_LIMITS = {
    "env_step_ratio": 4.0,
    "os_step_ratio": 5.0,
    "decision20_per_tick_ratio": 2.0,
    "first_step_warm_s": 1.5,
    "first_step_cold_s": 10.0,
    "teach_learn_s": 60.0,
}

_FIRST_STEP = """
import json, time
t0 = time.perf_counter()
import gymnasium as gym
import vicbench
env = gym.make(vicbench.ENV_IDS["nominal"])
env.reset(seed=0)
env.step(env.action_space.low)
first = time.perf_counter() - t0
from vicbench.kernels import tiers
tier = tiers.tier()
tiers.wait()  # a background compile: until this process runs compiled kernels (and the machine is quiet again)
print(json.dumps({"first": first, "tier": tier, "compiled_after": time.perf_counter() - t0}))
"""


def machine() -> str:
    """CPU model and core count (Linux /proc/cpuinfo, else platform)."""
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} cores, Python {platform.python_version()}, MuJoCo {mujoco.__version__}"


def episode_ratio(
    env: gym.Env, act: Callable[[Any], np.ndarray], block: int, every: int, seconds: float | None
) -> dict[str, float]:
    """Time a whole episode in blocks against raw mj_step from each block's start state; per-tick figures."""
    u = env.unwrapped
    model = u.loop.plant.model
    data = u.loop.plant.data
    raw = mujoco.MjData(model)
    obs, info = env.reset(seed=0)
    decisions_per_block = max(1, block // every)
    env_s = raw_s = 0.0
    ticks = 0
    done = False
    limit = None if seconds is None else round(seconds / u.params.dt)
    while not done:
        mujoco.mj_copyData(raw, model, data)
        t_before = info["ticks"]
        t0 = time.perf_counter()
        for _ in range(decisions_per_block):
            obs, _r, terminated, truncated, info = env.step(act(obs))
            if terminated or truncated:
                done = True
                break
        env_s += time.perf_counter() - t0
        n = info["ticks"] - t_before
        t0 = time.perf_counter()
        for _ in range(n):
            mujoco.mj_step(model, raw)
        raw_s += time.perf_counter() - t0
        ticks += n
        if limit is not None and ticks >= limit:
            done = True
    return {"ratio": env_s / raw_s, "us": env_s / ticks * 1e6, "mj_step_us": raw_s / ticks * 1e6, "ticks": ticks}


class _NullEnv(gym.Env):
    """The environment's interface without its simulation: what a Gymnasium step of this observation and info
    costs in Python alone (a fresh 33-float buffer as the observation's 14 views, the 15-key info)."""

    def __init__(self, like: gym.Env) -> None:
        u = like.unwrapped
        self.observation_space = u.observation_space
        self.action_space = u.action_space
        self._slices = tuple((key, slice(a, a + n)) for key, a, n in _OBS_LAYOUT)
        self._size = _OBS_SIZE
        self._force = np.zeros(3)
        sample = u.observation_space.sample()  # a valid observation, so the checker has nothing to say
        self._valid = np.concatenate(
            [np.asarray(sample[key], dtype=np.float64).reshape(-1) for key, _, _ in _OBS_LAYOUT]
        )

    def _obs(self) -> dict[str, np.ndarray]:
        buf = self._valid.copy()
        return {key: buf[s] for key, s in self._slices}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[dict, dict]:
        super().reset(seed=seed)
        return self._obs(), {}

    def step(self, action: np.ndarray) -> tuple[dict, float, bool, bool, dict]:
        k = action.copy()
        info = {
            "contact_force": self._force.copy(), "in_contact": True, "safety_stop": False, "stop_reason": "",
            "torque_saturated": False, "disturbance_active": False, "disturbance": "", "table_lift": 0.0,
            "tank_energy": 0.5, "ticks": 1, "reward_force": -0.1, "reward_position": -0.1,
            "reward_stiffness": float(k[0]) * 0.0, "action_clipped": False, "clipped_actions": 0,
        }  # fmt: skip
        return self._obs(), -0.2, False, False, info


def null_step_us(like: gym.Env, steps: int) -> float:
    """us per step of :class:`_NullEnv` behind the wrappers ``gym.make`` adds (checker, order, time limit)."""
    from gymnasium.wrappers import OrderEnforcing, PassiveEnvChecker, TimeLimit

    env = TimeLimit(OrderEnforcing(PassiveEnvChecker(_NullEnv(like))), max_episode_steps=steps + 1)
    env.reset(seed=0)
    k = like.unwrapped.action_space.low.copy()
    t0 = time.perf_counter()
    for _ in range(steps):
        env.step(k)
    return (time.perf_counter() - t0) / steps * 1e6


def _child_env(cache_dir: str | None, compile_policy: str | None = None) -> dict[str, str]:
    env = dict(os.environ)
    env.pop("VICBENCH_COMPILE", None)
    if compile_policy is not None:
        env["VICBENCH_COMPILE"] = compile_policy
    root = str(Path(vicbench.__file__).resolve().parent.parent)
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    return env


def first_step(cache_dir: str | None, compile_policy: str | None = None) -> dict[str, Any]:
    """import + gym.make + reset + first step in a fresh process (its own clock): ``first`` s, the kernels'
    ``tier`` at that step, and ``compiled_after``: s until the process runs compiled kernels."""
    out = subprocess.run(
        [sys.executable, "-c", _FIRST_STEP], env=_child_env(cache_dir, compile_policy), capture_output=True,
        text=True, check=True,
    )  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def warm_default_cache() -> None:
    """Fill the default kernel cache (a no-op when it is warm), so that the warm figure is warm."""
    subprocess.run(
        [sys.executable, "-m", "vicbench.benchmark.warmup"], env=_child_env(None), capture_output=True, text=True,
        check=True,
    )  # fmt: skip


def teach_learn_s(cache_dir: str) -> float:
    """``vicbench teach --out D`` then ``vicbench learn D --out M`` in fresh processes, wall s."""
    with tempfile.TemporaryDirectory() as tmp:
        env = _child_env(cache_dir)
        t0 = time.perf_counter()
        for args in (["teach", "--out", f"{tmp}/demos"], ["learn", f"{tmp}/demos", "--out", f"{tmp}/model.npz"]):
            subprocess.run(
                [sys.executable, "-m", "vicbench.cli", *args], env=env, capture_output=True, text=True, check=True
            )
        return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--block", type=int, default=200, help="ticks per timing block (default 200)")
    ap.add_argument("--seconds", type=float, default=None, help="cut each episode after this many s (default: whole)")
    ap.add_argument("--startup-repeats", type=int, default=3, help="warm start-up runs; the median is reported")
    ap.add_argument("--skip-startup", action="store_true", help="leave out the start-up figures")
    ap.add_argument("--skip-teach", action="store_true", help="leave out teach + learn")
    args = ap.parse_args()
    print(f"machine: {machine()}")
    load_start = os.getloadavg()
    print(f"load average at start (1, 5, 15 min): {load_start[0]:.2f} {load_start[1]:.2f} {load_start[2]:.2f}")
    result: dict[str, Any] = {}
    if not args.skip_startup:
        with tempfile.TemporaryDirectory() as cold:  # the default: a background compile, interpreted meanwhile
            got = first_step(cold)
        result["first_step_cold_s"] = round(got["first"], 3)
        result["first_step_cold_tier"] = got["tier"]
        result["cold_compiled_after_s"] = round(got["compiled_after"], 2)
        with tempfile.TemporaryDirectory() as cold:  # numba compiling in the process, at the first step
            got = first_step(cold, "foreground")
        result["first_step_cold_foreground_s"] = round(got["first"], 3)
        warm_default_cache()
        result["first_step_warm_s"] = round(
            statistics.median(first_step(None)["first"] for _ in range(max(1, args.startup_repeats))), 3
        )
    if not args.skip_teach:
        with tempfile.TemporaryDirectory() as cold:
            result["teach_learn_s"] = round(teach_learn_s(cold), 2)

    env_id = vicbench.ENV_IDS["nominal"]
    env = gym.make(env_id)
    k = env.unwrapped.action_space.low.copy()
    figures = {"env_step": episode_ratio(env, lambda _obs: k, args.block, 1, args.seconds)}
    null_us = null_step_us(env, figures["env_step"]["ticks"])
    env.close()
    env = gym.make(env_id)
    policy = make_policy("OS", env)
    policy.reset(0)
    figures["os_step"] = episode_ratio(env, policy.act, args.block, 1, args.seconds)
    env.close()
    env = gym.make(env_id, decision_every=20)
    figures["decision20_per_tick"] = episode_ratio(env, lambda _obs: k, args.block, 20, args.seconds)
    env.close()
    for name, f in figures.items():
        result[f"{name}_ratio"] = round(f["ratio"], 3)
        result[f"{name}_us"] = round(f["us"], 2)
        result[f"{name}_mj_step_us"] = round(f["mj_step_us"], 2)
        result[f"{name}_ticks"] = int(f["ticks"])
    result["null_step_us"] = round(null_us, 2)
    result["null_step_ratio"] = round(null_us / figures["env_step"]["mj_step_us"], 3)
    load_end = os.getloadavg()
    result["loadavg_start"] = [round(v, 2) for v in load_start]
    result["loadavg_end"] = [round(v, 2) for v in load_end]
    result["machine"] = machine()

    print(f"\n{'figure':52s} {'value':>9s} {'goal':>9s}  met")
    for key, (label, goal) in GOALS.items():
        if key not in result:
            print(f"{label:52s} {'skipped':>9s} {goal:>9s}")
            continue
        value = result[key]
        unit = "x" if key.endswith("ratio") else " s"
        met = value <= _LIMITS[key] if key != "teach_learn_s" else value < _LIMITS[key]
        print(f"{label:52s} {value:8.2f}{unit} {goal:>9s}  {'yes' if met else 'NO'}")
    for name, f in figures.items():
        print(f"  {name}: {f['us']:.1f} us/tick against raw mj_step {f['mj_step_us']:.1f} us/tick, {f['ticks']} ticks")
    if "first_step_cold_s" in result:
        print(
            f"  empty kernel cache: first step {result['first_step_cold_s']:.2f} s with the kernels "
            f"{result['first_step_cold_tier']} (compiled ones from {result['cold_compiled_after_s']:.1f} s on, "
            f"the background compile); with VICBENCH_COMPILE=foreground (numba compiling at the first step) "
            f"{result['first_step_cold_foreground_s']:.2f} s"
        )
    print(
        f"  the interface alone (the same observation and info, no simulation, gym.make's wrappers): "
        f"{null_us:.1f} us/step = {result['null_step_ratio']:.2f}x raw mj_step"
    )
    print(f"load average at end (1, 5, 15 min): {load_end[0]:.2f} {load_end[1]:.2f} {load_end[2]:.2f}")
    print("RESULT " + json.dumps(result))


if __name__ == "__main__":
    main()
