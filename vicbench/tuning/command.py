"""The ``vicbench tune`` subcommand: its arguments and what it runs (:func:`vicbench.tuning.study.run_tune`).

::

    vicbench tune --policy OS --condition random --trials N --seeds S --out DIR
                  [--backend local|ray] [--address A] [--workers W] [--objective penalized_rmse|...]
                  [--params Q_x,...] [--policy-param KEY=VALUE ...] [--stop-penalty P] [--tank-penalty P]
                  [--decision-every 20] [--episode-seconds T] [--held-out 5] [--no-heldout]
                  [--sampler-seed 0] [--startup-trials 4] [--no-progress]

Only the argument parser is built on import (no Optuna, no simulator).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import yaml

from vicbench.tuning.objective import DEFAULT_OBJECTIVE, DEFAULT_STOP_PENALTY, DEFAULT_TANK_PENALTY, OBJECTIVES

__all__ = ["add_tune_parser", "cmd_tune"]


def _names(text: str) -> list[str]:
    items = [s.strip() for s in text.split(",") if s.strip()]
    if not items:
        raise argparse.ArgumentTypeError(f"expected a comma-separated list of parameter names, got {text!r}")
    return items


def _key_value(text: str) -> tuple[str, Any]:
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    try:
        return key.strip(), yaml.safe_load(value)
    except yaml.YAMLError:
        return key.strip(), value


def add_tune_parser(sub: Any) -> None:
    """Add ``tune`` to the ``vicbench`` subcommands."""
    tu = sub.add_parser(
        "tune",
        help="tune a policy's parameters (Optuna TPE) on training seeds; compare on held-out seeds",
        description="Bayesian optimisation of a policy's declared parameters (docs/tuning.md). Rerun the same "
        "command to resume a killed tune; a larger --trials extends a finished one.",
    )
    tu.add_argument("--policy", default="OS", help="policy declaring tunable parameters (default: OS)")
    tu.add_argument("--condition", default="random", help="condition of the training episodes (default: random)")
    tu.add_argument("--trials", type=int, required=True, help="trials to have finished in the study (total)")
    tu.add_argument("--seeds", type=int, default=4, help="training seeds per trial (default 4)")
    tu.add_argument("--out", type=Path, required=True, metavar="DIR", help="study folder (resumable)")
    tu.add_argument("--backend", default="local", help="where episodes run: local (default) or ray")
    tu.add_argument("--address", help="with --backend ray: a running Ray cluster")
    tu.add_argument("--workers", type=int, default=1, help="worker processes per trial (default 1)")
    tu.add_argument(
        "--objective",
        default=DEFAULT_OBJECTIVE,
        choices=list(OBJECTIVES),
        help=f"what trials minimise (default {DEFAULT_OBJECTIVE}: " + OBJECTIVES[DEFAULT_OBJECTIVE] + ")",
    )
    tu.add_argument("--params", type=_names, help="parameter names to search (default: the policy's default set)")
    tu.add_argument(
        "--policy-param",
        action="append",
        type=_key_value,
        default=[],
        metavar="KEY=VALUE",
        help="fixed policy parameter under the searched ones (YAML value), repeatable",
    )
    tu.add_argument("--stop-penalty", type=float, default=DEFAULT_STOP_PENALTY, help="objective per safety stop [N]")
    tu.add_argument(
        "--tank-penalty", type=float, default=DEFAULT_TANK_PENALTY, help="objective per second below eps [N/s]"
    )
    tu.add_argument("--decision-every", type=int, default=20, help="control ticks per decision (default 20)")
    tu.add_argument("--episode-seconds", type=float, help="cap every episode at this many seconds")
    tu.add_argument("--held-out", type=int, default=5, help="held-out seeds per condition at the end (default 5)")
    tu.add_argument("--no-heldout", action="store_true", help="skip the held-out comparison")
    tu.add_argument("--sampler-seed", type=int, default=0, help="seed of the TPE sampler (default 0)")
    tu.add_argument("--startup-trials", type=int, default=4, help="random trials before TPE (default 4)")
    tu.add_argument("--no-progress", action="store_true", help="no progress bar")
    tu.set_defaults(func=cmd_tune)


def cmd_tune(args: argparse.Namespace) -> int:
    """Run ``vicbench tune``; the exit code (130 when interrupted: rerun to resume)."""
    from vicbench.benchmark.backends import make_backend
    from vicbench.errors import ConfigError
    from vicbench.tuning.config import TuneConfig
    from vicbench.tuning.study import best_params_path, run_tune

    if args.backend not in ("local", "ray"):
        raise ConfigError(f"--backend: {args.backend!r} is not one of local, ray")
    config = TuneConfig(
        policy=args.policy,
        condition=args.condition,
        seeds=args.seeds,
        params=tuple(args.params or ()),
        policy_params=dict(args.policy_param),
        objective=args.objective,
        stop_penalty=args.stop_penalty,
        tank_penalty=args.tank_penalty,
        decision_every=args.decision_every,
        episode_seconds=args.episode_seconds,
        held_out=0 if args.no_heldout else args.held_out,
        sampler_seed=args.sampler_seed,
        startup_trials=args.startup_trials,
    )
    if isinstance(args.workers, bool) or args.workers < 1:
        raise ConfigError(f"--workers: expected an integer >= 1, got {args.workers!r}")
    backend = None
    if args.backend != "local" or args.address is not None:
        backend = make_backend(args.backend, workers=args.workers, address=args.address)

    def log(msg: str) -> None:
        print(f"vicbench: {msg}", file=sys.stderr)

    try:
        result = run_tune(
            config,
            args.out,
            trials=args.trials,
            workers=args.workers,
            backend=backend,
            progress=not args.no_progress,
            log=log,
        )
    except KeyboardInterrupt:
        print(f"vicbench: interrupted; rerun the same command to resume the tune in {args.out}", file=sys.stderr)
        return 130
    if result.best_trial < 0:
        print(f"vicbench: no trial completed ({result.failed} failed; see {args.out}/trials.csv)", file=sys.stderr)
        return 1
    print(
        f"vicbench: {result.finished} trial(s) finished ({result.ran} now, {result.failed} failed); best "
        f"{config.objective} = {result.best_value:.4g} (trial {result.best_trial}), the policy's own parameters "
        f"{result.baseline_value:.4g}; {best_params_path(args.out)}:"
    )
    print(yaml.safe_dump(result.best_params, sort_keys=True, default_flow_style=None), end="")
    if result.heldout is not None:
        print(result.heldout.markdown, end="")
    return 0
