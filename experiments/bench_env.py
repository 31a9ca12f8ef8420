"""Steps per second of full table-cleaning episodes at constant stiffness.

Runs one full episode per condition (nominal, disturbed) with k = k_min (LS,
never safety-stopped), and, as the reference measured in the same run, the
bare closed loop (controller + physics, no environment bookkeeping) for the
same number of ticks. Prints a table and ends with ``RESULT {json}``.

    python experiments/bench_env.py [--seconds S]
"""

from __future__ import annotations

import argparse
import json
import time

import gymnasium as gym
import numpy as np

import vicbench
from vicbench.closed_loop import ClosedLoop


def _episode(condition: str, seconds: float | None) -> tuple[int, float]:
    env = gym.make(vicbench.ENV_IDS[condition], max_episode_seconds=seconds)
    k = env.unwrapped.action_space.low.copy()
    env.reset(seed=0)
    n = 0
    t0 = time.perf_counter()
    while True:
        _, _, term, trunc, _ = env.step(k)
        n += 1
        if term or trunc:
            break
    return n, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=None, help="cut episodes to this many seconds (default: full)")
    args = ap.parse_args()

    rows = {}
    for condition in ("nominal", "disturbed"):
        n, wall = _episode(condition, args.seconds)
        rows[condition] = (n, wall)

    loop = ClosedLoop()
    x0, r0 = loop.tcp_pose()
    k = np.full(3, 200.0)
    n_ref = rows["nominal"][0]
    t0 = time.perf_counter()
    for _ in range(n_ref):
        loop.tick(x0, r0, k)
    loop_wall = time.perf_counter() - t0

    print(f"{'what':38s} {'steps':>8s} {'wall s':>8s} {'steps/s':>9s} {'RTF':>6s}")
    for name, (n, wall) in rows.items():
        print(f"{'episode ' + name + ' (LS)':38s} {n:8d} {wall:8.2f} {n / wall:9.0f} {n / 1000 / wall:6.2f}")
    print(
        f"{'bare closed loop (reference)':38s} {n_ref:8d} {loop_wall:8.2f} {n_ref / loop_wall:9.0f} "
        f"{n_ref / 1000 / loop_wall:6.2f}"
    )
    nominal_sps = rows["nominal"][0] / rows["nominal"][1]
    result = {
        "steps_per_s_nominal": round(nominal_sps, 1),
        "steps_per_s_disturbed": round(rows["disturbed"][0] / rows["disturbed"][1], 1),
        "closed_loop_ticks_per_s": round(n_ref / loop_wall, 1),
        "ratio_env_over_closed_loop_time": round((rows["nominal"][1] / n_ref) / (loop_wall / n_ref), 3),
        "episode_steps": rows["nominal"][0],
    }
    print("RESULT " + json.dumps(result))


if __name__ == "__main__":
    main()
