"""Train the RL comparator (stable-baselines3) on the table-cleaning task and benchmark it.

Trains SAC (default) or PPO on :func:`vicbench.rl.make_rl_env` (a stiffness
decision every 20 ticks = 50 Hz, flat scaled observations, action in [-1, 1]),
saves the model, then runs it through the benchmark next to LS, HS and OS on
the same conditions, and prints the summary table. The reward is the env's
(force tracking in contact, position error, a small stiffness cost, a penalty
at a safety stop; see ``TableCleaningParams.reward``).

    python experiments/train_rl.py [--algo SAC] [--steps 50000] [--condition disturbed] [--out runs/rl]

Needs the ``rl`` extra (``pip install "vicbench[rl]"``). A few 10^4 steps take
minutes on a CPU; the paper has no RL result to compare against, so this is
the benchmark's comparator, not a reproduction.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from vicbench.benchmark import PolicySpec, load_suite, run_suite
from vicbench.rl import make_rl_env


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--algo", default="SAC", choices=["SAC", "PPO", "TD3"])
    ap.add_argument("--steps", type=int, default=50_000, help="environment decisions to train for")
    ap.add_argument("--condition", default="disturbed", choices=["nominal", "disturbed"])
    ap.add_argument("--decision-every", type=int, default=20)
    ap.add_argument("--episode-seconds", type=float, default=30.0, help="training episode length")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="runs/rl")
    args = ap.parse_args()

    import stable_baselines3 as sb3

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    env = make_rl_env(
        args.condition,
        decision_every=args.decision_every,
        max_episode_seconds=args.episode_seconds,
        params={"randomize_disturbances": True},
    )
    model = getattr(sb3, args.algo)("MlpPolicy", env, seed=args.seed, verbose=1, device="cpu")
    model.learn(total_timesteps=args.steps, progress_bar=False)
    model_path = out / f"{args.algo.lower()}_{args.condition}.zip"
    model.save(str(model_path))
    print(f"model saved to {model_path}")

    suite = load_suite("default")
    suite = dataclasses.replace(
        suite,
        name="rl",
        policies=(*suite.policies, PolicySpec("SB3", {"path": str(model_path), "algo": args.algo})),
        env_kwargs={**suite.env_kwargs, "decision_every": args.decision_every},
    )
    result = run_suite(suite, out / "benchmark")
    print(result.report.markdown if result.report else "")


if __name__ == "__main__":
    main()
