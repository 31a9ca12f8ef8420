"""Why the residual learner (``vicbench train --residual OS``) scores worse than OS: an ablation on the offset.

A residual run's action ``a`` in [-1, 1]^3 is an offset ``s a`` (``s`` = ``residual_scale`` N/m) added to OS's
stiffness, so ``a = 0`` is OS exactly. Three things are compared on the held-out evaluation seeds of the RL
study (``EVAL_SEED_BASE + i``) at the RL decision period (``decision_every`` 20), nominal condition:

* ``OS``: the paper's OS policy on the benchmark env at that decision period;
* ``residual a=0``: the residual RL task with the offset held at zero (must equal ``OS``, episode by episode);
* ``residual model``: each trained residual model given on the command line, deterministic (its mean action),
  and the mean |offset| it applies (N/m per axis).

If ``residual a=0`` equals ``OS`` and the models score worse, the learned offsets, not the wrapper or the
decision period, are what loses against OS.

    python experiments/rl_residual_ablation.py runs/rl_long/sac-residual-OS-s0 [more run dirs] [--seeds 5]

Ends with ``RESULT {json}`` (``os_force_rmse_z``, ``zero_offset_force_rmse_z``, ``zero_equals_os``, per model
``models: {run: {force_rmse_z, mean_abs_offset}}``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import vicbench  # noqa: E402
from vicbench.metrics import compute_metrics  # noqa: E402
from vicbench.policies import make_policy  # noqa: E402
from vicbench.rl import make_rl_env  # noqa: E402
from vicbench.rl.config import EVAL_SEED_BASE  # noqa: E402


def os_episode(seed: int, decision_every: int) -> float:
    env = gym.make(vicbench.ENV_IDS["nominal"], decision_every=decision_every)
    policy = make_policy("OS", env)
    obs, _ = env.reset(seed=seed)
    policy.reset(seed)
    while True:
        obs, _, terminated, truncated, _ = env.step(policy.act(obs))
        if terminated or truncated:
            break
    rmse = float(compute_metrics(env.unwrapped.episode_record())["force_rmse_z"])
    env.close()
    return rmse


def residual_episode(seed: int, decision_every: int, predict: object | None) -> tuple[float, np.ndarray]:
    """F_z RMSE of one residual-task episode and the mean |offset| (N/m) its actions applied."""
    env = make_rl_env("nominal", decision_every=decision_every, residual="OS")
    obs, _ = env.reset(seed=seed)
    offsets = []
    while True:
        a = np.zeros(3) if predict is None else np.clip(predict(obs), -1.0, 1.0)
        offsets.append(np.abs(a) * env.residual_scale)
        obs, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            break
    rmse = float(compute_metrics(env.unwrapped.episode_record())["force_rmse_z"])
    env.close()
    return rmse, np.mean(offsets, axis=0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="*", type=Path, help="residual run directories (model.zip inside)")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--decision-every", type=int, default=20)
    args = ap.parse_args()
    seeds = [EVAL_SEED_BASE + i for i in range(args.seeds)]
    de = args.decision_every
    os_rmse = [os_episode(s, de) for s in seeds]
    zero = [residual_episode(s, de, None)[0] for s in seeds]
    print(f"{'seed':>8} {'OS':>8} {'a=0':>8}")
    for s, a, b in zip(seeds, os_rmse, zero, strict=True):
        print(f"{s:>8} {a:8.4f} {b:8.4f}")
    result: dict[str, object] = {
        "decision_every": de,
        "seeds": seeds,
        "os_force_rmse_z": float(np.mean(os_rmse)),
        "zero_offset_force_rmse_z": float(np.mean(zero)),
        "zero_equals_os": bool(os_rmse == zero),
        "models": {},
    }
    if args.runs:
        from stable_baselines3 import SAC

        for run in args.runs:
            model = SAC.load(str(run / "model.zip"), device="cpu")

            def predict(obs: np.ndarray, model: SAC = model) -> np.ndarray:
                return model.predict(obs, deterministic=True)[0]

            rows = [residual_episode(s, de, predict) for s in seeds]
            rmse = float(np.mean([r[0] for r in rows]))
            offset = np.mean([r[1] for r in rows], axis=0)
            result["models"][str(run)] = {"force_rmse_z": rmse, "mean_abs_offset": offset.round(1).tolist()}
            print(f"{run}: F_z RMSE {rmse:.3f} N, mean |offset| {offset.round(1).tolist()} N/m (x, y, z)")
    print(f"OS {result['os_force_rmse_z']:.3f} N, residual with a = 0 {result['zero_offset_force_rmse_z']:.3f} N")
    print("RESULT " + json.dumps(result))


if __name__ == "__main__":
    main()
