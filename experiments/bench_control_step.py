"""Cost of one 1 kHz control tick (controller + physics) against raw ``mujoco.mj_step``.

Both are measured in the same run on the same model and state (the sponge
pressed on the table, so contacts are active): the reference is ``mj_step`` on
a copy of the plant's ``MjData``; the tick is :meth:`vicbench.ClosedLoop.tick`
(Pinocchio model terms, the whole-body impedance law, the virtual base, the
Stribeck friction update and one ``mj_step``). A breakdown shows where the
time goes. Prints a table and ends with one line ``RESULT {json}``.

    python experiments/bench_control_step.py [--ticks 5000] [--repeats 5]
"""

from __future__ import annotations

import argparse
import json
import time

import mujoco
import numpy as np

from vicbench.closed_loop import ClosedLoop


def _best_us(fn, n: int, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, (time.perf_counter() - t0) / n)
    return best * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ticks", type=int, default=5000, help="ticks per timing repeat")
    ap.add_argument("--repeats", type=int, default=5, help="repeats; the best is reported")
    args = ap.parse_args()

    loop = ClosedLoop()
    x0, r0 = loop.tcp_pose()
    k = np.full(3, 500.0)
    x_d = np.array([x0[0], x0[1], loop.plant.table_height - 0.04])
    for _ in range(1500):  # settle into contact
        loop.tick(x_d, r0, k)
    assert loop.plant.in_contact(), "benchmark state must be in contact"
    plant, ctrl = loop.plant, loop.controller
    m = plant.model
    raw = mujoco.MjData(m)
    mujoco.mj_copyData(raw, m, plant.data)

    def raw_step() -> None:
        mujoco.mj_step(m, raw)

    def tick() -> None:
        loop.tick(x_d, r0, k)

    q, qd = plant.q, plant.qd

    def controller_only() -> None:
        ctrl.terms.invalidate()  # measure the model evaluation too (the loop caches it per state)
        ctrl.compute(q, qd, x_d, r0, k)

    def model_terms() -> None:
        ctrl.terms.invalidate()
        ctrl.terms.update(q, qd)

    def plant_step() -> None:
        plant.step()

    n, r = args.ticks, args.repeats
    mj_us = _best_us(raw_step, n, r)
    tick_us = _best_us(tick, n, r)
    ctrl_us = _best_us(controller_only, n, r)
    terms_us = _best_us(model_terms, n, r)
    plant_us = _best_us(plant_step, n, r)
    ratio = tick_us / mj_us
    rtf = 1000.0 / tick_us  # simulated ms per wall ms

    rows = [
        ("raw mujoco.mj_step (reference)", mj_us),
        ("plant.step (Stribeck update + mj_step)", plant_us),
        ("controller.compute (all)", ctrl_us),
        ("  of which Pinocchio model terms", terms_us),
        ("  of which impedance + eq. (4) + base (numpy/LAPACK)", ctrl_us - terms_us),
        ("full tick (read state, control, actuate, step)", tick_us),
    ]
    print(f"{'what':55s} {'us':>8s} {'x mj_step':>10s}")
    for name, us in rows:
        print(f"{name:55s} {us:8.2f} {us / mj_us:10.2f}")
    print(f"real-time factor of the full tick: {rtf:.1f}x  (target: tick within 3x of mj_step; got {ratio:.2f}x)")
    result = {
        "tick_us": round(tick_us, 3),
        "mj_step_us": round(mj_us, 3),
        "ratio_vs_mj_step": round(ratio, 3),
        "rtf": round(rtf, 3),
        "controller_us": round(ctrl_us, 3),
        "model_terms_us": round(terms_us, 3),
        "plant_step_us": round(plant_us, 3),
    }
    print("RESULT " + json.dumps(result))


if __name__ == "__main__":
    main()
