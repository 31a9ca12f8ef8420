"""Throughput of the execution backends and of vectorised environments.

1. The same sweep (OS with two force weights, LS, HS x nominal, disturbed x seeds, short episodes) on the local
   backend with 1 and 2 workers and on the Ray backend with 2 workers (a local Ray, started before the timing;
   its start-up is reported separately, as a cluster outlives one sweep). Reported: episodes/s and the
   efficiency against 1 worker, ``(eps/s with n workers) / (n x eps/s with 1 worker)``; the three episode
   tables are checked identical (wall-clock columns aside).
2. ``gymnasium.make_vec`` with 1 and 2 sub-envs, sync and async: env steps/s summed over the sub-envs, against
   the 1 sub-env sync vector env timed in the same run.

Run: ``python experiments/bench_scale.py [--seeds 2] [--episode-seconds 3] [--vec-steps 1500]``; needs the ray
extra. Ends with one line ``RESULT {json}``.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import tempfile
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pandas as pd

import vicbench
from vicbench.benchmark import read_episodes_csv
from vicbench.benchmark.backends import LocalBackend, RayBackend
from vicbench.benchmark.sweep import SweepConfig, expand_sweep, run_sweep

WALL_CLOCK = ["wall_s", "ticks_per_s"]


def sweep_config(seeds: int, episode_seconds: float, decision_every: int) -> SweepConfig:
    """The benchmarked sweep."""
    return SweepConfig.from_dict(
        {
            "name": "bench_scale",
            "policies": [{"name": "OS", "params": {"solver": "exact"}}, "LS", "HS"],
            "conditions": ["nominal", "disturbed"],
            "seeds": seeds,
            "env_kwargs": {"max_episode_seconds": episode_seconds, "decision_every": decision_every},
            "grid": {"policy.OS.Q": [800.0, 3200.0]},
        }
    )


def time_backends(sweep: SweepConfig, root: Path) -> dict[str, Any]:
    """Episodes/s of local 1, local 2 and ray 2 workers on ``sweep``; tables compared."""
    import ray

    out: dict[str, Any] = {}
    runs = {"local_1": LocalBackend(workers=1), "local_2": LocalBackend(workers=2)}
    for name, backend in runs.items():
        t0 = time.perf_counter()
        run = run_sweep(sweep, root / name, backend=backend, progress=False)
        out[name] = {"wall_s": time.perf_counter() - t0, "episodes": len(run.result.ran)}
    t0 = time.perf_counter()
    RayBackend(workers=2)._connect(ray)  # a local Ray with 2 CPUs, as `--backend ray --workers 2` starts it
    ray_start = time.perf_counter() - t0
    try:
        t0 = time.perf_counter()
        run = run_sweep(sweep, root / "ray_2", backend=RayBackend(workers=2), progress=False)
        out["ray_2"] = {"wall_s": time.perf_counter() - t0, "episodes": len(run.result.ran)}
    finally:
        ray.shutdown()
    ref = read_episodes_csv(root / "local_1" / "episodes.csv").drop(columns=WALL_CLOCK)
    identical = True
    for name in ("local_2", "ray_2"):
        other = read_episodes_csv(root / name / "episodes.csv").drop(columns=WALL_CLOCK)
        try:
            pd.testing.assert_frame_equal(ref, other, check_exact=True)
        except AssertionError:
            identical = False
    base = out["local_1"]["episodes"] / out["local_1"]["wall_s"]
    for name, workers in (("local_1", 1), ("local_2", 2), ("ray_2", 2)):
        eps = out[name]["episodes"] / out[name]["wall_s"]
        episode_wall = read_episodes_csv(root / name / "episodes.csv")["wall_s"].to_numpy()
        out[name].update(
            episodes_per_s=eps,
            efficiency=eps / (workers * base),
            workers=workers,
            # time the workers spent inside episodes / (workers x sweep wall time): the rest is start-up and
            # scheduling; per-episode times grow when the machine's cores are shared with other processes
            busy_fraction=float(episode_wall.sum()) / (workers * out[name]["wall_s"]),
            median_episode_s=float(np.median(episode_wall)),
            max_episode_s=float(episode_wall.max()),
        )
    return {"backends": out, "ray_start_s": ray_start, "tables_identical": identical}


def vec_steps_per_s(env_id: str, num_envs: int, mode: str, steps: int, decision_every: int) -> float:
    """Sub-env steps/s of ``gym.make_vec(env_id, num_envs, mode)`` over ``steps`` vector steps (after reset)."""
    vec = gym.make_vec(
        env_id, num_envs=num_envs, vectorization_mode=mode, max_episode_seconds=60.0, decision_every=decision_every
    )
    try:
        vec.reset(seed=list(range(num_envs)))
        action = np.tile(np.array([400.0, 400.0, 600.0]), (num_envs, 1))
        for _ in range(20):  # warm-up
            vec.step(action)
        t0 = time.perf_counter()
        for _ in range(steps):
            vec.step(action)
        return steps * num_envs / (time.perf_counter() - t0)
    finally:
        vec.close()


def time_vector_envs(steps: int) -> dict[str, Any]:
    """Env steps/s for 1 vs 2 sub-envs, sync and async, per env id and decision period, against 1 sub-env sync.

    ``decision_every=1``: one env step is one 1 kHz tick; ``decision_every=10``: ten ticks per step
    (``steps // 10`` vector steps).
    """
    out: dict[str, Any] = {}
    for cond, env_id in vicbench.ENV_IDS.items():
        for every in (1, 10):
            n_steps = max(20, steps // every)
            rates = {
                f"{mode}_{n}": vec_steps_per_s(env_id, n, mode, n_steps, every)
                for mode in ("sync", "async")
                for n in (1, 2)
            }
            ref = rates["sync_1"]
            out[f"{cond}_every{every}"] = {
                "env_id": env_id,
                "decision_every": every,
                "steps_per_s": rates,
                "ratio_vs_sync_1": {k: v / ref for k, v in rates.items()},
            }
    return out


def main() -> None:
    """Run both measurements and print the ``RESULT`` line."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--episode-seconds", type=float, default=3.0)
    parser.add_argument("--decision-every", type=int, default=10)
    parser.add_argument("--vec-steps", type=int, default=1500)
    args = parser.parse_args()
    logging.getLogger("ray").setLevel(logging.WARNING)
    sweep = sweep_config(args.seeds, args.episode_seconds, args.decision_every)
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="bench_scale_") as tmp:
        scale = time_backends(sweep, Path(tmp))
    vector = time_vector_envs(args.vec_steps)
    for name, r in scale["backends"].items():
        print(
            f"{name:8s} {r['episodes']:3d} episodes in {r['wall_s']:6.1f} s: "
            f"{r['episodes_per_s']:.2f} episodes/s, efficiency {r['efficiency']:.2f} vs 1 worker; "
            f"busy {r['busy_fraction']:.2f}, median episode {r['median_episode_s']:.2f} s "
            f"(max {r['max_episode_s']:.2f})"
        )
    print(f"ray start-up {scale['ray_start_s']:.1f} s (not in the ray timing); tables identical: "
          f"{scale['tables_identical']}")  # fmt: skip
    for cond, r in vector.items():
        cells = ", ".join(f"{k} {v:.0f}/s ({r['ratio_vs_sync_1'][k]:.2f}x)" for k, v in r["steps_per_s"].items())
        print(f"make_vec {cond}: {cells}")
    result = {
        "sweep": {
            "episodes": len(expand_sweep(sweep).episodes),
            "episode_seconds": args.episode_seconds,
            "decision_every": args.decision_every,
        },
        **scale,
        "make_vec": vector,
        "cpu_count": os.cpu_count(),
        "load_avg_1min": {"start": load_before[0], "end": os.getloadavg()[0]},
    }
    print("RESULT " + json.dumps(result, sort_keys=True))


if __name__ == "__main__":
    main()
