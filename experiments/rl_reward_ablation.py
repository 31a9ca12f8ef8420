"""Is the RL task learnable as posed? The reward ranks hand-written policies, and the observation's scale.

Part 1 (reward): runs fixed policies through the RL task's own reward
(:class:`vicbench.rl.QPReward`, the weights of :class:`vicbench.rl.RLRewardWeights`)
and prints, per policy, the return, its terms (force, stiffness, tank, stop) and
the benchmark's ``force_rmse_z``. The policies:

* ``LS``, ``HS``, ``OS``: the benchmark's baselines;
* ``Fint-g``: k_x = k_y = k_min and k_z from the force error alone, an integrator
  ``k_z <- clip(k_z + g (F_d,z - F_hat,z))`` updated each decision while
  ``F_d,z > 1 N`` (``g`` in N/m per N per decision);
* ``residual-OS+dk``: OS's stiffness with a constant offset on every axis
  (what ``vicbench train --residual OS`` can express).

A reward that lets RL learn the task must rank a policy that tracks the force
better (lower ``force_rmse_z``, no more stops, no tank below eps) above one that
does not: ``Fint`` and ``OS`` far above ``LS``.

Part 2 (observation): the per-entry statistics of the scaled RL vector over
the OS episode (mean, std, min, max): an entry whose std is far below 0.1 is
one the network can hardly see (its scale is wrong for the task).

    python experiments/rl_reward_ablation.py [--seconds 20] [--seeds 0] [--condition nominal] [--out FILE.json]

Ends with one line ``RESULT {json}``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from vicbench.io_atomic import atomic_write_text
from vicbench.metrics import compute_metrics
from vicbench.policies import make_policy
from vicbench.rl import OBS_SCALES, RLRewardWeights, make_rl_env, rl_observation_vector


class ForceIntegrator:
    """k_z from the force error alone (an integrator), k_x = k_y = k_min."""

    def __init__(self, env: Any, gain: float) -> None:
        qp = env.unwrapped.params.qp
        self.low = np.array(qp.k_min, dtype=np.float64)
        self.high = np.array(qp.k_max, dtype=np.float64)
        self.gain = float(gain)
        self.k = self.low.copy()

    def reset(self, seed: int | None = None) -> None:
        self.k = self.low.copy()

    def act(self, obs: Any) -> np.ndarray:
        fd = float(obs["ref_force"][2])
        if fd > 1.0:
            err = fd - float(obs["force_est"][2])
            self.k[2] = min(max(self.k[2] + self.gain * err, self.low[2]), self.high[2])
        return self.k.copy()


class OffsetOS:
    """OS's stiffness plus a constant offset on every axis, clipped to the bounds."""

    def __init__(self, env: Any, offset: float) -> None:
        self.os = make_policy("OS", env)
        qp = env.unwrapped.params.qp
        self.low = np.array(qp.k_min, dtype=np.float64)
        self.high = np.array(qp.k_max, dtype=np.float64)
        self.offset = float(offset)

    def reset(self, seed: int | None = None) -> None:
        self.os.reset(seed=seed)

    def act(self, obs: Any) -> np.ndarray:
        return np.clip(np.asarray(self.os.act(obs), dtype=np.float64) + self.offset, self.low, self.high)


def _policy(name: str, env: Any) -> Any:
    if name.startswith("Fint-"):
        return ForceIntegrator(env, float(name.split("-", 1)[1]))
    if name.startswith("residual-OS"):
        return OffsetOS(env, float(name.removeprefix("residual-OS")))
    return make_policy(name, env)


def run_episode(
    name: str, condition: str, seed: int, seconds: float | None, weights: RLRewardWeights
) -> tuple[dict[str, Any], list[np.ndarray]]:
    """One episode of ``name`` under the RL reward: return, reward terms, metrics; and the scaled vectors."""
    kw: dict[str, Any] = {} if seconds is None else {"max_episode_seconds": seconds}
    rl = make_rl_env(condition, reward=weights, **kw)
    env = rl.env  # the QPReward wrapper: N/m actions, Dict observations, the RL reward
    policy = _policy(name, env)
    obs, _ = env.reset(seed=seed)
    policy.reset(seed=seed)
    terms = {"force": 0.0, "stiffness": 0.0, "tank": 0.0, "stop": 0.0}
    total, n = 0.0, 0
    vectors = [rl_observation_vector(obs)]
    while True:
        obs, reward, terminated, truncated, info = env.step(policy.act(obs))
        total += float(reward)
        n += 1
        for key, value in info["rl_reward_terms"].items():
            terms[key] += float(value)
        vectors.append(rl_observation_vector(obs))
        if terminated or truncated:
            break
    m = compute_metrics(env.unwrapped.episode_record())
    rl.close()
    # the same episode's return had the stop term charged at most 100 decisions (train's default horizon)
    cut = round(-terms["stop"] / weights.stop_penalty) if weights.stop_penalty > 0 else 0
    capped = total - terms["stop"] - weights.stop_penalty * min(cut, 100)
    row = {
        "policy": name,
        "condition": condition,
        "seed": seed,
        "decisions": n,
        "return": total,
        "return_stop_h100": capped,
        "decisions_cut": cut,
        **{f"r_{k}": v for k, v in terms.items()},
        "force_rmse_z": float(m["force_rmse_z"]),
        "safety_stop": bool(m["safety_stop"]),
        "tank_below_eps_steps": int(m["tank_below_eps_steps"]),
        "mean_k_z": float(m["mean_k_z"]),
    }
    return row, vectors


def obs_stats(vectors: list[np.ndarray]) -> list[dict[str, Any]]:
    """Mean, std, min and max of each entry of the scaled RL vector."""
    x = np.asarray(vectors, dtype=np.float64)
    names = [f"{k}[{i}]" for k in OBS_SCALES for i in range(3 if k not in ("tank_energy", "time", "phase") else 1)]
    return [
        {"entry": names[j], "mean": x[:, j].mean(), "std": x[:, j].std(), "min": x[:, j].min(), "max": x[:, j].max()}
        for j in range(x.shape[1])
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--condition", default="nominal")
    ap.add_argument("--seeds", default="0", help="comma-separated episode seeds")
    ap.add_argument("--seconds", type=float, default=20.0, help="episode cap in s (0: full episodes)")
    ap.add_argument(
        "--policies", default="LS,HS,OS,Fint-0.5,Fint-2,Fint-8,residual-OS+100,residual-OS-100", help="comma-separated"
    )
    ap.add_argument("--stop-penalty", type=float, help="override RLRewardWeights.stop_penalty")
    ap.add_argument("--tank-penalty", type=float, help="override RLRewardWeights.tank_penalty")
    ap.add_argument("--stop-horizon", type=int, help="override RLRewardWeights.stop_horizon")
    ap.add_argument("--out", type=Path, help="also write the result as JSON here")
    args = ap.parse_args()
    seconds = None if args.seconds <= 0 else args.seconds
    w = RLRewardWeights()
    if args.stop_penalty is not None or args.tank_penalty is not None or args.stop_horizon is not None:
        w = RLRewardWeights(
            force_scale=w.force_scale,
            stop_horizon=args.stop_horizon,
            tank_penalty=w.tank_penalty if args.tank_penalty is None else args.tank_penalty,
            stop_penalty=w.stop_penalty if args.stop_penalty is None else args.stop_penalty,
        )
    rows: list[dict[str, Any]] = []
    stats: list[dict[str, Any]] = []
    t0 = time.perf_counter()
    for name in args.policies.split(","):
        for seed in (int(s) for s in args.seeds.split(",")):
            row, vectors = run_episode(name, args.condition, seed, seconds, w)
            rows.append(row)
            if name == "OS" and not stats:
                stats = obs_stats(vectors)
            print(
                f"{name:>18} seed {seed}: return {row['return']:10.2f} [stop<=100: {row['return_stop_h100']:9.2f}] "
                f"(force {row['r_force']:9.2f}, stiffness "
                f"{row['r_stiffness']:8.2f}, tank {row['r_tank']:7.1f}, stop {row['r_stop']:8.1f}) "
                f"F_z RMSE {row['force_rmse_z']:.2f} N, mean k_z {row['mean_k_z']:.0f}, "
                f"T<eps ticks {row['tank_below_eps_steps']}, stop {row['safety_stop']}",
                flush=True,
            )
    if stats:
        print("\nscaled RL observation over the OS episode (entry: mean std min max)")
        for s in stats:
            flag = "  <- hardly varies" if s["std"] < 0.02 else ""
            print(f"  {s['entry']:>18}: {s['mean']:8.3f} {s['std']:8.4f} {s['min']:8.3f} {s['max']:8.3f}{flag}")
    result = {
        "condition": args.condition,
        "seconds": seconds,
        "weights": w.to_dict(),
        "rows": rows,
        "obs_stats": stats,
        "wall_s": time.perf_counter() - t0,
    }
    if args.out is not None:
        atomic_write_text(args.out, json.dumps(result, indent=1, default=float))
    print("RESULT " + json.dumps({k: v for k, v in result.items() if k != "obs_stats"}, default=float))


if __name__ == "__main__":
    main()
