"""Cost of one 1 kHz control tick (controller + physics) against raw ``mujoco.mj_step``.

Both are measured in the same run on the same model and state (the sponge
pressed on the table, so contacts are active): the reference is ``mj_step`` on
a copy of the plant's ``MjData``; the tick is :meth:`vicbench.ClosedLoop.tick`
(one ``computeAllTerms``, the compiled whole-body impedance kernel, the
virtual base, the plant's friction update and one ``mj_step``). A breakdown
shows where the time goes; the NumPy oracle of the controller is timed too.
Every figure is the median of ``--repeats`` interleaved rounds (the machine is
shared; run it twice and read the spread).

With ``--compile`` it also measures, in fresh processes, the first call of
every kernel of the 1 kHz path with an empty numba cache (the JIT) and again
with the cache filled: what the cache saves per process.

Prints a table and ends with one line ``RESULT {json}``.

    python experiments/bench_control_step.py [--ticks 3000] [--repeats 7] [--compile]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import mujoco
import numpy as np

from vicbench.closed_loop import ClosedLoop
from vicbench.control.numpy_impedance import NumpyImpedanceController
from vicbench.kernels import impedance

_FIRST_CALLS = """
import json, time
t0 = time.perf_counter()
import numpy as np
from vicbench.closed_loop import ClosedLoop
from vicbench.control.momentum_observer import MomentumObserver
from vicbench.kernels.tank import tank_advance
from vicbench.optimize import ExactSolver
loop = ClosedLoop()
obs = MomentumObserver(loop.controller.terms.model, views=loop.controller.views)
obs.reset(loop.plant.q, loop.plant.qd)
t1 = time.perf_counter()
x, r = loop.tcp_pose()
out = loop.tick(x, r, np.full(3, 500.0))
obs.update(loop.plant.q, loop.plant.qd, out.arm_torque, 1e-3)
v = np.zeros(3)
tank_advance(0.5, v, v, v, np.zeros(9), v, 0.4, np.inf, True, 1e-3)
ExactSolver().solve_many(np.array([[0, 0, 0.01, 0, 0, 0.01, 0, 0, 10, 200, 200, 200, 0.5, 1e-3]]))
t2 = time.perf_counter()
print(json.dumps({"setup_s": t1 - t0, "first_calls_s": t2 - t1}))
"""


def _first_calls(cache_dir: str) -> dict:
    env = {**os.environ, "NUMBA_CACHE_DIR": cache_dir}
    res = subprocess.run([sys.executable, "-c", _FIRST_CALLS], env=env, capture_output=True, text=True, check=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def _median_us(fns: dict, n: int, repeats: int) -> dict[str, float]:
    """Median over ``repeats`` interleaved rounds of ``n`` calls of each function, us per call."""
    times: dict[str, list[float]] = {name: [] for name in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            t0 = time.perf_counter()
            for _ in range(n):
                fn()
            times[name].append((time.perf_counter() - t0) / n * 1e6)
    return {name: statistics.median(v) for name, v in times.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ticks", type=int, default=3000, help="calls per timing round")
    ap.add_argument("--repeats", type=int, default=7, help="interleaved rounds; the median is reported")
    ap.add_argument("--compile", action="store_true", help="also time the kernels' first calls, cold and cached")
    args = ap.parse_args()

    loop = ClosedLoop()
    x0, r0 = loop.tcp_pose()
    k = np.full(3, 500.0)
    x_d = np.array([x0[0], x0[1], loop.plant.table_height - 0.04])
    for _ in range(1500):  # settle into contact
        loop.tick(x_d, r0, k)
    assert loop.plant.in_contact(), "benchmark state must be in contact"
    plant, ctrl = loop.plant, loop.controller
    views = ctrl.views
    m = plant.model
    raw = mujoco.MjData(m)
    mujoco.mj_copyData(raw, m, plant.data)
    oracle = NumpyImpedanceController(ctrl.terms.model, ctrl.params)
    oracle.reset(plant.q)
    q, qd = plant.q, plant.qd
    views.evaluate(q, qd)
    out = np.zeros(impedance.O_SIZE)
    no_ctrl, no_act = np.zeros(0), np.zeros(0, dtype=np.int64)
    base_v = np.zeros(3)

    def raw_step() -> None:
        mujoco.mj_step(m, raw)

    def tick() -> None:
        loop.tick(x_d, r0, k)

    def tick_into() -> None:
        loop.tick_into(x_d, r0, k)

    def model_terms() -> None:
        views.invalidate()  # measure the model evaluation (the loop evaluates each state once)
        views.evaluate(q, qd)

    def kernel_only() -> None:
        impedance.impedance_tick(
            views.mass_matrix, views.bias, views.gravity, views.joint_jacobians, views.joint_rotation,
            views.joint_translation, q, qd, x_d, r0, k, *ctrl.kernel_args()[:2], base_v, out, no_ctrl, no_act,
        )  # fmt: skip

    def numpy_controller() -> None:
        oracle.terms.invalidate()
        oracle.compute(q, qd, x_d, r0, k)

    def plant_step() -> None:
        plant.step()

    fns = {
        "mj_step": raw_step,
        "plant_step": plant_step,
        "model_terms": model_terms,
        "kernel": kernel_only,
        "numpy_controller": numpy_controller,
        "tick_into": tick_into,
        "tick": tick,
    }
    us = _median_us(fns, args.ticks, args.repeats)
    mj_us = us["mj_step"]
    ratio = us["tick"] / mj_us
    rtf = 1000.0 / us["tick"]  # simulated ms per wall ms

    rows = [
        ("raw mujoco.mj_step (reference)", us["mj_step"]),
        ("plant.step (friction update + mj_step)", us["plant_step"]),
        ("Pinocchio computeAllTerms (one per tick)", us["model_terms"]),
        ("compiled impedance kernel (eqs. 1-5, damping, base)", us["kernel"]),
        ("  the same law in NumPy/LAPACK (oracle, with its model terms)", us["numpy_controller"]),
        ("full tick, ClosedLoop.tick_into (no output snapshot)", us["tick_into"]),
        ("full tick, ClosedLoop.tick (read, control, actuate, step)", us["tick"]),
    ]
    print(f"medians of {args.repeats} interleaved rounds of {args.ticks} calls, contact state")
    print(f"{'what':62s} {'us':>8s} {'x mj_step':>10s}")
    for name, value in rows:
        print(f"{name:62s} {value:8.2f} {value / mj_us:10.2f}")
    print(f"real-time factor of the full tick: {rtf:.1f}x  (target: tick within 3x of mj_step; got {ratio:.2f}x)")
    result = {
        "tick_us": round(us["tick"], 3),
        "mj_step_us": round(mj_us, 3),
        "ratio_vs_mj_step": round(ratio, 3),
        "tick_ratio": round(ratio, 3),
        "rtf": round(rtf, 3),
        "kernel_us": round(us["kernel"], 3),
        "numpy_controller_us": round(us["numpy_controller"], 3),
        "model_terms_us": round(us["model_terms"], 3),
        "plant_step_us": round(us["plant_step"], 3),
    }
    if args.compile:
        with tempfile.TemporaryDirectory() as cache:
            cold = _first_calls(cache)
            warm = _first_calls(cache)
        print(
            f"first calls of the 1 kHz kernels: {cold['first_calls_s']:.2f} s with an empty cache (JIT), "
            f"{warm['first_calls_s']:.2f} s from the cache: the cache saves "
            f"{cold['first_calls_s'] - warm['first_calls_s']:.2f} s per process"
        )
        result["compile_cold_s"] = round(cold["first_calls_s"], 3)
        result["compile_cached_s"] = round(warm["first_calls_s"], 3)
    print("RESULT " + json.dumps(result))


if __name__ == "__main__":
    main()
