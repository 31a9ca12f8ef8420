"""The long RL runs of issue 22, resumable: PPO, SAC and residual SAC over three seeds, in stages.

One command starts (or continues) everything::

    nohup nice -n 5 python experiments/rl_long_runs.py > runs/rl_long.log 2>&1 &

Each run is a ``vicbench train`` directory under ``--runs-dir`` (default
``runs/rl_long``): PPO to 1 000 000 decisions on ``SubprocVecEnv`` with one
process per core, SAC and residual SAC (``--residual OS``) to 200 000, seeds
0, 1, 2, all on ``random`` programs, evaluated every 5 % of the run on
``--eval-episodes`` (5) held-out seeds x {nominal, disturbed, random}, full
episodes. The runs advance in stages (10 %, 25 %, 50 %, 100 % of their
steps), every run to a stage before any goes further, by raising ``--steps``
on the same directory (``vicbench train`` continues from the checkpoint), so
a cut session leaves comparable curves for every algorithm and seed. After
each stage of each run its curve is written to
``--curves-dir/rl_curve_<run>.csv`` (default ``experiments/``).

Killed at any point, the same command resumes: a finished stage returns at
once, an unfinished one resumes from its last checkpoint (every 1 % of the
run). ``--report`` then regenerates ``experiments/REPORT_rl.md`` through
``experiments/rl_study.py``.

A quick end-to-end check (tiny budgets, short evaluation episodes, nothing
written to ``experiments/``)::

    python experiments/rl_long_runs.py --tiny

Ends with one line ``RESULT {json}``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from vicbench.rl.curves import write_curve  # noqa: E402

STAGES = (0.1, 0.25, 0.5, 1.0)
"""Fractions of each run's steps; every run reaches a stage before any goes past it."""


@dataclass(frozen=True)
class Run:
    """One training run: algorithm, seed, final decisions, residual base (or None)."""

    algo: str
    seed: int
    steps: int
    residual: str | None = None

    @property
    def name(self) -> str:
        return f"{self.algo}{'-residual-' + self.residual if self.residual else ''}-s{self.seed}"


def plan(ppo_steps: int, sac_steps: int, seeds: list[int], only: set[str] | None) -> list[Run]:
    """Every run, seed-major so that the first seed of every algorithm comes first."""
    runs = []
    for seed in seeds:
        runs += [Run("ppo", seed, ppo_steps), Run("sac", seed, sac_steps), Run("sac", seed, sac_steps, "OS")]
    return [r for r in runs if only is None or r.name.rsplit("-s", 1)[0] in only]


def stage_steps(run: Run, fraction: float, envs: int, n_steps: int) -> int:
    """Decisions at ``fraction`` of ``run``: a multiple of the PPO rollout (of ``envs`` otherwise)."""
    unit = n_steps * envs if run.algo == "ppo" else envs
    if fraction >= 1.0:
        return run.steps - run.steps % envs
    return max(unit, round(run.steps * fraction / unit) * unit)


def trained_steps(out: Path) -> int:
    """Decisions the run in ``out`` is checkpointed at (0: none yet)."""
    state = out / "checkpoint" / "state.json"
    if not state.is_file():
        return 0
    return int(json.loads(state.read_text(encoding="utf-8"))["steps"])


def command(run: Run, steps: int, args: argparse.Namespace, envs: int) -> list[str]:
    """The ``vicbench train`` command of ``run`` at ``steps`` (everything but ``--steps`` fixed per run)."""
    eval_every = max(1, run.steps // 20)
    cmd = [sys.executable, "-m", "vicbench.cli", "train", "--algo", run.algo, "--condition", "random"]
    cmd += ["--steps", str(steps), "--seed", str(run.seed), "--envs", str(envs), "--out", str(args.runs_dir / run.name)]
    cmd += ["--eval-every", str(eval_every), "--eval-episodes", str(args.eval_episodes)]
    cmd += ["--eval-conditions", "nominal,disturbed,random", "--checkpoint-every", str(max(1, run.steps // 100))]
    cmd += ["--n-steps", str(args.n_steps), "--eval-workers", str(envs), "--no-progress"]
    if args.eval_seconds:
        cmd += ["--eval-seconds", str(args.eval_seconds)]
    if args.episode_seconds:
        cmd += ["--episode-seconds", str(args.episode_seconds)]
    if args.learning_starts is not None:
        cmd += ["--learning-starts", str(args.learning_starts)]
    if run.residual:
        cmd += ["--residual", run.residual]
    return cmd


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs-dir", type=Path, default=ROOT / "runs" / "rl_long")
    ap.add_argument("--curves-dir", type=Path, default=ROOT / "experiments")
    ap.add_argument("--ppo-steps", type=int, default=1_000_000)
    ap.add_argument("--sac-steps", type=int, default=200_000)
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--only", help="comma-separated run kinds: ppo, sac, sac-residual-OS (default: all)")
    ap.add_argument("--envs", type=int, default=os.cpu_count() or 1, help="processes per run (default: cores)")
    ap.add_argument("--n-steps", type=int, default=1024, help="PPO decisions per env per rollout")
    ap.add_argument("--eval-episodes", type=int, default=5)
    ap.add_argument("--eval-seconds", type=float, help="cap evaluation episodes (default: full episodes)")
    ap.add_argument("--episode-seconds", type=float, help="cap training episodes (default: full episodes)")
    ap.add_argument("--learning-starts", type=int, help="SAC random transitions before updates (default: 1000)")
    ap.add_argument("--stages", default=",".join(f"{f:g}" for f in STAGES), help="fractions of each run's steps")
    ap.add_argument("--report", action="store_true", help="regenerate the report when all runs are done")
    ap.add_argument("--tiny", action="store_true", help="an end-to-end check: tiny budgets under runs/rl_tiny")
    args = ap.parse_args()
    if args.tiny:
        args.runs_dir = ROOT / "runs" / "rl_tiny"
        args.curves_dir = args.runs_dir / "curves"
        args.ppo_steps, args.sac_steps, args.n_steps, args.stages = 1024, 600, 64, "0.5,1"
        args.seeds, args.eval_episodes, args.eval_seconds, args.episode_seconds = "0,1", 1, 4.0, 5.0
        args.learning_starts = 100
    only = set(args.only.split(",")) if args.only else None
    runs = plan(args.ppo_steps, args.sac_steps, [int(s) for s in args.seeds.split(",")], only)
    args.runs_dir.mkdir(parents=True, exist_ok=True)
    args.curves_dir.mkdir(parents=True, exist_ok=True)
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    t0 = time.perf_counter()
    stages = sorted({min(1.0, float(f)) for f in args.stages.split(",")} | {1.0})
    for fraction in stages:
        for run in runs:
            envs = args.envs
            steps = stage_steps(run, fraction, envs, args.n_steps)
            if trained_steps(args.runs_dir / run.name) > steps:  # e.g. a run taken further alone (--only)
                continue
            print(f"[{time.strftime('%H:%M:%S')}] {run.name}: to {steps} decisions", flush=True)
            done = subprocess.run(command(run, steps, args, envs), cwd=ROOT, env=env, check=False)
            if done.returncode != 0:
                raise SystemExit(f"rl_long_runs: {run.name} failed (exit {done.returncode}); rerun to resume")
            write_curve(args.runs_dir / run.name, args.curves_dir / f"rl_curve_{run.name}.csv")
    result = {"runs": [r.name for r in runs], "wall_s": time.perf_counter() - t0, "curves": str(args.curves_dir)}
    if args.report or args.tiny:
        report = args.curves_dir / "REPORT_rl.md" if args.tiny else ROOT / "experiments" / "REPORT_rl.md"
        cmd = [sys.executable, str(ROOT / "experiments" / "rl_study.py"), "--curves-dir", str(args.curves_dir)]
        cmd += ["--report", str(report), "--figure", str(args.curves_dir / "rl_curves.png")]
        if args.eval_seconds:
            cmd += ["--eval-seconds", str(args.eval_seconds)]
        ablation = sorted((ROOT / "experiments").glob("rl_reward_ablation_*.json"))
        if ablation:
            cmd += ["--ablation", *map(str, ablation)]
        subprocess.run(cmd, cwd=ROOT, env=env, check=True)
        result["report"] = str(report)
    print("RESULT " + json.dumps(result))


if __name__ == "__main__":
    main()
