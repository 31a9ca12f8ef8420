"""Where an ``env.step`` at one tick per step spends its time, and two measurements behind docs/performance.md.

1. **The step, split** (a whole nominal episode, seed 0, constant k = k_min, ``decision_every = 1``): the
   step's fast path timed piece by piece in the order it runs: the undisturbed-window check, the action copy
   and the observation buffer, the compiled call with its bookkeeping (``_run_compiled`` around
   ``env_tick.run_packed``: start the decision, its tick, the observation), and ``end_decision`` (reward,
   info, observation dict).
2. **Argument unboxing**: a compiled call with zero ticks, its 12 arguments (the packed form the env uses) or
   the 73 of ``run_ticks`` passed one by one, with the caches warm, and after 32 MB of other memory were read
   (the caches flushed): what the call itself costs, not its ticks.
3. **Python between calls**: the same one-tick call in a loop from tick 12 000 of the same episode on (in
   contact; the sensor noise off in these calls), alone, and with the env's ``end_decision`` (Python only) run
   between the calls: how much the Python of a step slows the compiled tick after it.

The first run compiles ``run_ticks`` for the one-by-one call (a separate specialisation, ~20 s once).

    python experiments/step_costs.py [--repeats 3000]

Ends with ``RESULT {json}``: ``split_us`` (piece -> us per step), ``call_12_args_warm_us``,
``call_12_args_flushed_us``, ``call_73_args_warm_us``, ``call_73_args_flushed_us``, ``tick_alone_us``,
``tick_after_python_us``, ``loadavg``.
"""

from __future__ import annotations

import argparse
import inspect
import json
import os
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import vicbench  # noqa: E402
from vicbench.envs.table_cleaning import Decision  # noqa: E402
from vicbench.kernels import env_tick as tick  # noqa: E402

_NONE = np.empty(0)
_PER_CALL = ("noise", "noise_row", "k", "i0", "n", "result", "a", "obs")


def split(env: gym.Env) -> dict[str, float]:
    """The fast path of ``TableCleaningEnv.step`` piece by piece over a whole episode (us per step), the
    env's own methods in the order ``step`` calls them (the sensor noise as configured: 0.02 N m nominal)."""
    u = env.unwrapped
    env.reset(seed=0)
    k0 = u.action_space.low.copy()
    pc = time.perf_counter_ns
    t = np.zeros(4)
    n = 0
    while True:
        t0 = pc()
        ok = u._undisturbed_for(1)
        t1 = pc()
        k = k0.copy()
        obs = np.empty(tick.OBS_SIZE)
        t2 = pc()
        u._run_compiled(k, 1, k, obs)
        t3 = pc()
        out = u.end_decision(Decision(k, False), obs)
        t4 = pc()
        t += [t1 - t0, t2 - t1, t3 - t2, t4 - t3]
        n += 1
        if out[2] or out[3] or not ok:
            break
    names = ("window check", "action copy + buffer", "compiled call + bookkeeping", "end_decision")
    return {name: float(v / n / 1e3) for name, v in zip(names, t, strict=True)}


def unpacked_args(u: object) -> tuple:
    """``run_ticks``'s episode-constant arguments one by one, in its order (from the env's pack)."""
    values = dict(zip((e[0] for e in tick.RUN_TICKS_PACK), u._packed.values, strict=True))
    return tuple(values[p] for p in inspect.signature(tick.run_ticks.py_func).parameters if p not in _PER_CALL)


def call_cost(u: object, repeats: int, packed: bool, flush: np.ndarray | None) -> float:
    """us per zero-tick call, the caches flushed before each (``flush`` read) or not; the arguments are built
    once, outside the timed call."""
    k = u.action_space.low.copy()
    pc = time.perf_counter_ns
    if packed:
        call_args = (*u._run_pack, u._noise, -1, k, u._tick, 0, u._run_result, _NONE, _NONE)
        fn = tick.run_packed
    else:
        per_call = {"noise": u._noise, "noise_row": -1, "k": k, "i0": u._tick, "n": 0,
                    "result": u._run_result, "a": _NONE, "obs": _NONE}  # fmt: skip
        it = iter(unpacked_args(u))
        names = inspect.signature(tick.run_ticks.py_func).parameters
        call_args = tuple(per_call[p] if p in per_call else next(it) for p in names)
        fn = tick.run_ticks
    total = 0
    for _ in range(repeats):
        if flush is not None:
            flush.sum()
        t = pc()
        fn(*call_args)
        total += pc() - t
    return total / repeats / 1e3


def tick_cost(env: gym.Env, repeats: int, python_between: bool) -> float:
    """us per one-tick compiled call, from tick 12 000 on (in contact), alone or with end_decision between."""
    u = env.unwrapped
    env.reset(seed=0)
    k = u.action_space.low.copy()
    for _ in range(12000):
        env.step(k)
    pc = time.perf_counter_ns
    decision = Decision(k.copy(), False)
    total = 0
    for _ in range(repeats):
        t = pc()
        tick.run_packed(*u._run_pack, u._noise, -1, k, u._tick, 1, u._run_result, _NONE, _NONE)
        total += pc() - t
        u._tick += 1
        if python_between:
            u.end_decision(decision)
    return total / repeats / 1e3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=3000)
    args = ap.parse_args()
    print(f"load average at start: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    env = gym.make(vicbench.ENV_IDS["nominal"])
    pieces = split(env)
    print("env.step at one tick per step, a whole nominal episode, us per step:")
    for name, us in pieces.items():
        print(f"  {name:24s} {us:7.2f}")
    print(f"  {'sum':24s} {sum(pieces.values()):7.2f}")
    u = env.unwrapped
    env.reset(seed=0)
    for _ in range(100):
        env.step(u.action_space.low.copy())
    call_cost(u, 1, False, None)  # compiles the one-by-one specialisation (once per install)
    flush = np.ones(4_000_000)
    result: dict[str, object] = {"split_us": {k: round(v, 2) for k, v in pieces.items()}}
    for packed, label in ((True, "12"), (False, "73")):
        for mode, f in (("warm", None), ("flushed", flush)):
            us = call_cost(u, args.repeats, packed, f)
            result[f"call_{label}_args_{mode}_us"] = round(us, 2)
            print(f"zero-tick call, {label} arguments, caches {mode}: {us:.2f} us")
    alone = tick_cost(env, args.repeats, False)
    between = tick_cost(env, args.repeats, True)
    result["tick_alone_us"], result["tick_after_python_us"] = round(alone, 2), round(between, 2)
    print(f"one-tick call in a loop: alone {alone:.2f} us, with end_decision between the calls {between:.2f} us")
    result["loadavg"] = [round(v, 2) for v in os.getloadavg()]
    print(f"load average at end: {' '.join(f'{v:.2f}' for v in result['loadavg'])}")
    print("RESULT " + json.dumps(result))


if __name__ == "__main__":
    main()
