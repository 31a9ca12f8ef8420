"""The ``vicbench`` command line: ``run``, ``report``, ``learn``, ``teach``, ``train``, ``list``.

::

    vicbench run [--suite FILE|NAME] [--policies LS,HS,OS,pkg.mod:Cls] [--conditions nominal,disturbed]
                 [--seeds N|0,4,7] [--workers N] [--backend local|ray] [--address RAY_ADDRESS]
                 [--out DIR] [--env-kwarg KEY=VALUE ...]
                 [--env-id CONDITION=ENV_ID ...] [--retry-failed] [--no-figures] [--no-progress]
    vicbench run --sweep SWEEP.yaml [--extend] [--seeds N] [--workers N] [--backend local|ray] [--address A]
                 [--out DIR] [--retry-failed] [--no-progress]
    vicbench report RUN_DIR [--no-figures]
    vicbench learn DEMOS_DIR --out MODEL.npz [--config FIT.yaml] [--n-components K]
    vicbench teach --out DEMOS_DIR [--demos 3] [--seed S] [--overwrite]
    vicbench train --algo sac|ppo|td3 --condition C --steps N --seed S --envs N --out DIR [--residual OS] [...]
    vicbench tune --policy OS --condition random --trials N --seeds S --out DIR [...]  (docs/tuning.md)
    vicbench list                      (policies, suites, conditions, metrics)

Exit codes: 0 success; 1 some episodes failed (``run``); 2 a usage or
:class:`~vicbench.errors.VicbenchError` error (one line on stderr, no
traceback); 130 interrupted (a ``run`` resumes when rerun with the same ``--out``).
"""

from __future__ import annotations

import argparse
import datetime as _dt
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from vicbench import __version__
from vicbench.errors import ConfigError, VicbenchError

__all__ = ["build_parser", "main"]


def _csv_list(text: str) -> list[str]:
    items = [s.strip() for s in text.split(",") if s.strip()]
    if not items:
        raise argparse.ArgumentTypeError(f"expected a comma-separated list, got {text!r}")
    return items


def _seeds(text: str) -> int | list[int]:
    try:
        if "," in text:
            return [int(s) for s in text.split(",") if s.strip()]
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected N or a comma-separated list of seeds, got {text!r}") from None


def _key_value(text: str) -> tuple[str, Any]:
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    from vicbench.config_loading import parse_yaml

    try:
        return key.strip(), parse_yaml(value, f"{key.strip()}={value}")
    except ConfigError as exc:
        if "not valid YAML" not in str(exc):  # a duplicate key or an alias bomb: refused
            raise argparse.ArgumentTypeError(str(exc)) from None
        return key.strip(), value


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``vicbench`` (exposed for tests and documentation)."""
    parser = argparse.ArgumentParser(prog="vicbench", description="Variable impedance control benchmark (MOCA).")
    parser.add_argument("--version", action="version", version=f"vicbench {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    run = sub.add_parser("run", help="run a benchmark suite (resumes an interrupted run in the same --out)")
    run.add_argument("--suite", help="suite YAML file or built-in suite name (default: default)")
    run.add_argument("--policies", type=_csv_list, help="comma-separated policy names/import paths (overrides suite)")
    run.add_argument("--conditions", type=_csv_list, help="comma-separated condition names (overrides suite)")
    run.add_argument("--seeds", type=_seeds, help="N (seeds 0..N-1) or a comma-separated list (overrides suite)")
    run.add_argument(
        "--workers", type=int, help="worker processes, or CPUs of a local Ray (1 = in-process; overrides suite)"
    )
    run.add_argument(
        "--backend",
        default="local",
        help="where episodes run: local (process pool, default) or ray (Ray tasks; needs the ray extra)",
    )
    run.add_argument("--address", help="with --backend ray: a running Ray cluster (auto, HOST:6379, ray://HOST:10001)")
    run.add_argument("--out", type=Path, help="run directory (default: runs/<timestamp>)")
    run.add_argument(
        "--env-kwarg",
        action="append",
        type=_key_value,
        default=[],
        metavar="KEY=VALUE",
        help="extra gym.make keyword argument for every condition (YAML value), repeatable",
    )
    run.add_argument(
        "--env-id",
        action="append",
        type=_key_value,
        default=[],
        metavar="CONDITION=ENV_ID",
        help="map a condition to an env id, repeatable",
    )
    run.add_argument(
        "--sweep",
        metavar="NAME|SWEEP.yaml",
        help="run a built-in sweep by name (see `vicbench list`) or a sweep file (grids and random draws)",
    )
    run.add_argument(
        "--extend",
        action="store_true",
        help="let a grown suite or sweep (more seeds, policies, grid values) run into --out: only new episodes run",
    )
    run.add_argument(
        "--max-episodes",
        type=int,
        metavar="N",
        help="refuse a suite or sweep of more than N episodes (default: its max_episodes, 20000)",
    )
    run.add_argument("--retry-failed", action="store_true", help="rerun failed episodes found in --out")
    run.add_argument("--no-figures", action="store_true", help="skip the figures")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    run.set_defaults(func=_cmd_run)

    rep = sub.add_parser("report", help="re-render tables and figures of a run directory from its episode files")
    rep.add_argument("run_dir", type=Path, metavar="RUN_DIR")
    rep.add_argument("--no-figures", action="store_true", help="skip the figures")
    rep.set_defaults(func=_cmd_report)

    learn = sub.add_parser("learn", help="fit the GMM/GMR reference model from a directory of demonstrations")
    learn.add_argument("demos_dir", type=Path, metavar="DEMOS_DIR")
    learn.add_argument("--out", type=Path, required=True, metavar="MODEL.npz", help="model file to write")
    learn.add_argument("--config", type=Path, metavar="FIT.yaml", help="GMMFitConfig fields as YAML")
    learn.add_argument("--n-components", type=int, metavar="K", help="fixed number of components (no BIC search)")
    learn.set_defaults(func=_cmd_learn)

    teach = sub.add_parser("teach", help="record demonstrations of the cleaning task with the simulated teacher")
    teach.add_argument(
        "--out", type=Path, required=True, metavar="DEMOS_DIR", help="folder for demo_000.npz/.json, ..."
    )
    teach.add_argument("--demos", type=int, default=3, help="number of demonstrations (default 3)")
    teach.add_argument("--seed", type=int, default=0, help="seed of the first demonstration (default 0)")
    teach.add_argument("--overwrite", action="store_true", help="replace existing demonstrations in --out")
    teach.add_argument(
        "--workers",
        type=int,
        help="processes recording demonstrations at once (default: the cores, at most --demos; the same files)",
    )
    teach.set_defaults(func=_cmd_teach)

    _add_train_parser(sub)

    from vicbench.tuning.command import add_tune_parser

    add_tune_parser(sub)

    lst = sub.add_parser("list", help="list policies, suites, sweeps, conditions and metrics")
    lst.set_defaults(func=_cmd_list)
    return parser


def _suite_from_args(args: argparse.Namespace) -> Any:
    from vicbench.benchmark import PolicySpec, load_suite

    suite = load_suite(args.suite if args.suite is not None else "default")
    changes: dict[str, Any] = {}
    if args.env_id:
        changes["env_ids"] = {**suite.env_ids, **{str(k): str(v) for k, v in args.env_id}}
    if args.policies:
        by_label = {p.label: p for p in suite.policies}
        by_name = {p.name: p for p in suite.policies}
        changes["policies"] = tuple(by_label.get(n) or by_name.get(n) or PolicySpec(n) for n in args.policies)
    if args.conditions:
        changes["conditions"] = tuple(args.conditions)
    if args.seeds is not None:
        changes["seeds"] = args.seeds
    if args.workers is not None:
        changes["workers"] = args.workers
    if args.no_figures:
        changes["figures"] = False
    if args.max_episodes is not None:
        changes["max_episodes"] = args.max_episodes
    if changes:
        suite = suite.replace(**changes)
    if args.env_kwarg:  # the user's values win over the suite's, ``params`` merged key by key
        suite = suite.with_env_kwargs(dict(args.env_kwarg))
    return suite


def _backend_from_args(args: argparse.Namespace, suite: Any) -> Any:
    from vicbench.benchmark.backends import make_backend

    if args.backend == "local" and args.address is None:
        return None  # the runner's default: a local pool of the suite's workers
    workers = args.workers if args.workers is not None else suite.workers
    return make_backend(args.backend, workers=workers, address=args.address, start_method=suite.start_method)


def _cmd_run_sweep(args: argparse.Namespace) -> int:
    from vicbench.benchmark.runner import sigterm_as_interrupt
    from vicbench.benchmark.sweep import load_sweep, run_sweep

    clashing = [
        f"--{n.replace('_', '-')}" for n in ("policies", "conditions", "env_kwarg", "env_id") if getattr(args, n)
    ]
    if args.suite is not None:
        clashing.insert(0, "--suite")
    if clashing:
        raise ConfigError(f"--sweep: {', '.join(clashing)} cannot be combined with a sweep file (edit the sweep)")
    sweep = load_sweep(args.sweep)
    changes: dict[str, Any] = {}
    if args.seeds is not None:
        changes["seeds"] = args.seeds
    if args.no_figures:
        changes["figures"] = False
    if args.max_episodes is not None:
        changes["max_episodes"] = args.max_episodes
    if changes:
        sweep = sweep.replace(suite=sweep.suite.replace(**changes))
    backend = _backend_from_args(args, sweep.suite)
    out = args.out or Path("runs") / _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    _warm_kernels()
    try:
        with sigterm_as_interrupt():
            run = run_sweep(
                sweep,
                out,
                backend=backend,
                workers=args.workers,
                progress=not args.no_progress,
                extend=args.extend,
                retry_failed=args.retry_failed,
                figures=not args.no_figures,
            )
    except KeyboardInterrupt:
        _interrupted(out)
        return 130
    result = run.result
    _warn_damaged(result.damaged, "that episode was rerun")
    if run.report is not None:
        print(run.report.markdown, end="")
    print(
        f"vicbench: {len(result.ran)} episode(s) run, {len(result.skipped)} resumed, "
        f"{len(result.failed)} failed; results in {out}",
        file=sys.stderr,
    )
    return 1 if result.failed else 0


def _interrupted(out: Path) -> None:
    """Say what an interrupted run left: a resumable folder, or nothing at all (stopped while planning)."""
    if (out / "config.json").is_file():
        print(f"vicbench: interrupted; finished episodes are saved, rerun with --out {out} to resume", file=sys.stderr)
    else:
        print("vicbench: interrupted before the run folder was written; nothing to resume", file=sys.stderr)


def _warn_damaged(lines: Sequence[str], action: str) -> None:
    for line in lines:
        print(f"vicbench: warning: {line}; {action}", file=sys.stderr)


def _warm_kernels() -> None:
    """Compile the environment's kernels once, here, when the cache lacks them, and say so.

    Otherwise the first run of an install sits at 0/N while every worker compiles the same kernels.
    """
    from vicbench.benchmark.warmup import warm
    from vicbench.kernels.jit import CACHE_DIR, cached
    from vicbench.kernels.tiers import ENV_KERNELS

    if cached(*ENV_KERNELS) or CACHE_DIR is None:  # no cache: every worker compiles anyway
        return
    seconds = warm()  # the first env prints "compiling kernels, once per install"; None: another process did
    if seconds is not None:
        print(f"vicbench: kernels compiled in {seconds:.0f} s; starting the episodes", file=sys.stderr)


def _cmd_run(args: argparse.Namespace) -> int:
    from vicbench.benchmark import run_suite
    from vicbench.benchmark.runner import sigterm_as_interrupt

    if args.sweep is not None:
        return _cmd_run_sweep(args)
    out = args.out or Path("runs") / _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out: {str(out)!r} is an existing file, not a run folder; choose another --out")
    suite = _suite_from_args(args)
    backend = _backend_from_args(args, suite)
    if args.extend:
        from vicbench.benchmark.run_folder import extend_run_folder

        extend_run_folder(out, suite)
    try:
        with sigterm_as_interrupt():
            result = run_suite(
                suite,
                out,
                progress=not args.no_progress,
                retry_failed=args.retry_failed,
                backend=backend,
                before_episodes=_warm_kernels,
            )
    except KeyboardInterrupt:
        _interrupted(out)
        return 130
    assert result.report is not None
    _warn_damaged(result.damaged, "that episode was rerun")
    print(result.report.markdown, end="")
    print(
        f"vicbench: {len(result.ran)} episode(s) run, {len(result.skipped)} resumed, "
        f"{len(result.failed)} failed; results in {out}",
        file=sys.stderr,
    )
    return 1 if result.failed else 0


def _cmd_report(args: argparse.Namespace) -> int:
    from vicbench.benchmark import write_report
    from vicbench.benchmark.run_folder import lock_run_folder

    figures = False if args.no_figures else None
    sweep_markdown = ""
    if args.run_dir.is_dir():
        with lock_run_folder(args.run_dir, "RUN_DIR"):  # not while a run owns the folder
            report = write_report(args.run_dir, figures=figures)
            sweep_markdown = _report_sweep(args.run_dir, figures=not args.no_figures)
    else:
        report = write_report(args.run_dir, figures=figures)  # names the missing folder
    _warn_damaged(report.damaged, "rerun `vicbench run` on this folder to redo that episode")
    print(report.markdown + sweep_markdown, end="")
    return 0


def _report_sweep(run_dir: Path, figures: bool = True) -> str:
    """On a sweep folder, also re-render the grouped summary and the sweep's figure; its markdown ("" if none)."""
    from vicbench.benchmark.sweep import read_sweep_file, write_sweep_report

    plan = read_sweep_file(run_dir)
    return write_sweep_report(run_dir, plan, figures=figures).markdown if plan is not None else ""


def _cmd_learn(args: argparse.Namespace) -> int:
    from vicbench.config_loading import from_mapping, load_yaml
    from vicbench.learning import GMMFitConfig, learn_from_directory

    out: Path = args.out
    if out.is_dir():
        raise ConfigError(f"--out: {str(out)!r} is a folder; give a model file path (MODEL.npz)")
    if out.parent.exists() and not out.parent.is_dir():
        raise ConfigError(f"--out: {str(out)!r} cannot be created: {str(out.parent)!r} is a file, not a folder")
    values: dict[str, Any] = {}
    if args.config is not None:
        loaded = load_yaml(args.config, f"--config {str(args.config)!r}") or {}
        if not isinstance(loaded, dict):
            raise ConfigError(f"--config: expected a mapping of GMMFitConfig fields in {str(args.config)!r}")
        values.update(loaded)
    if args.n_components is not None:
        values["n_components"] = args.n_components
    config = from_mapping(GMMFitConfig, values)
    result = learn_from_directory(args.demos_dir, args.out, config)
    rep = result.report
    print(f"vicbench: fitted K = {rep.chosen_k} on {rep.n_samples} samples in {rep.fit_time_s:.1f} s -> {args.out}")
    return 0


def _usable_cpus() -> int:
    """The CPUs this process may run on (its affinity where the platform says, else the machine's count)."""
    try:
        return len(os.sched_getaffinity(0)) or 1
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _cmd_teach(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from vicbench import teaching
    from vicbench.learning.demo_set import check_demo_target

    try:  # --out is checked before anything is simulated
        check_demo_target(args.out, overwrite=args.overwrite)
    except ConfigError as exc:
        raise ConfigError(f"--out: {exc}") from None
    from vicbench.kernels.jit import announce_compile

    workers = args.workers if args.workers is not None else max(1, min(_usable_cpus(), args.demos, 64))
    announce_compile(("impedance.impedance_tick", "observer.observer_update"))  # the teacher's closed loop
    if workers > 1 and args.demos > 1:
        # each process compiles (or loads) the kernels itself, then records whole demonstrations
        bar = tqdm(total=args.demos, unit="demo", desc=f"teaching on {min(workers, args.demos)} processes")

        def progress(k: int, n_demos: int, i: int, n: int) -> None:
            bar.update(1)

    else:
        bar = tqdm(total=0, unit="tick", unit_scale=True, desc="teaching", dynamic_ncols=True)
        state = {"demo": -1}

        def progress(k: int, n_demos: int, i: int, n: int) -> None:
            if k != state["demo"]:
                state["demo"] = k
                bar.reset(total=n)
                bar.set_description(f"demonstration {k + 1}/{n_demos}")
            bar.n = i
            bar.refresh()

    try:
        paths = teaching.teach(
            args.out, args.demos, args.seed, progress=progress, overwrite=args.overwrite, workers=workers
        )
    finally:
        bar.close()
    for path in paths:
        print(path)
    return 0


def _add_train_parser(sub: Any) -> None:
    """``vicbench train``: a stable-baselines3 agent on the RL task (see :mod:`vicbench.rl.train`)."""
    tr = sub.add_parser("train", help="train an RL stiffness policy (stable-baselines3), resumably")
    tr.add_argument("--algo", default="sac", type=str.lower, choices=["sac", "ppo", "td3"], help="default: sac")
    tr.add_argument("--condition", default="random", help="nominal, disturbed or random (default: random)")
    tr.add_argument("--steps", type=int, required=True, help="environment decisions to train for")
    tr.add_argument("--seed", type=int, default=0)
    tr.add_argument("--envs", type=int, default=1, help="parallel environment processes (SubprocVecEnv if > 1)")
    tr.add_argument("--out", type=Path, required=True, help="run directory (rerun the same command to resume)")
    tr.add_argument("--decision-every", type=int, default=20, help="control ticks per decision (default: 20)")
    tr.add_argument("--episode-seconds", type=float, help="cap training episodes at this many seconds")
    tr.add_argument("--eval-every", type=int, default=0, help="decisions between evaluations (0: at the end)")
    tr.add_argument("--eval-episodes", type=int, default=1, help="held-out seeds per evaluation condition")
    tr.add_argument("--eval-conditions", type=_csv_list, help="conditions evaluated (default: --condition)")
    tr.add_argument("--eval-seconds", type=float, help="cap evaluation episodes at this many seconds")
    tr.add_argument("--checkpoint-every", type=int, default=0, help="decisions between checkpoints (0: at the end)")
    tr.add_argument("--learning-starts", type=int, default=1000, help="random transitions before updates (sac/td3)")
    tr.add_argument("--n-steps", type=int, default=1024, help="ppo: decisions per env per rollout (default: 1024)")
    tr.add_argument("--batch-size", type=int, help="mini-batch (default: SB3's, 64 ppo / 256 sac, td3)")
    tr.add_argument("--buffer-size", type=int, default=300_000, help="sac/td3 replay capacity (default: 300000)")
    tr.add_argument("--residual", choices=["OS"], help="learn an offset added to this policy's stiffness")
    tr.add_argument("--residual-scale", type=float, default=400.0, help="N/m of offset at |a| = 1 (default: 400)")
    tr.add_argument("--eval-workers", type=int, default=1, help="processes for the evaluation episodes")
    tr.add_argument("--no-progress", action="store_true", help="no progress bar")
    tr.set_defaults(func=_cmd_train)


def _cmd_train(args: argparse.Namespace) -> int:
    from vicbench.rl.config import TrainConfig
    from vicbench.rl.train import train

    config = TrainConfig(
        algo=args.algo,
        condition=args.condition,
        steps=args.steps,
        seed=args.seed,
        envs=args.envs,
        decision_every=args.decision_every,
        episode_seconds=args.episode_seconds,
        eval_every=args.eval_every,
        eval_episodes=args.eval_episodes,
        eval_conditions=tuple(args.eval_conditions or ()),
        eval_seconds=args.eval_seconds,
        checkpoint_every=args.checkpoint_every,
        learning_starts=args.learning_starts,
        n_steps=args.n_steps,
        batch_size=args.batch_size,
        buffer_size=args.buffer_size,
        residual=args.residual,
        residual_scale=args.residual_scale,
    )
    command = "vicbench train " + " ".join(sys.argv[1:][1:] if sys.argv[1:2] == ["train"] else [])
    try:
        result = train(
            config, args.out, progress=not args.no_progress, command=command.strip(), eval_workers=args.eval_workers
        )
    except KeyboardInterrupt:
        print(f"vicbench: interrupted; rerun the same command to resume from {args.out}/checkpoint", file=sys.stderr)
        return 130
    summary = ", ".join(f"{k} {v:.3g}" for k, v in result.final_eval.items())
    print(
        f"vicbench: trained {result.steps} decisions in {result.wall_s:.0f} s"
        f"{f' (resumed at {result.resumed_from})' if result.resumed_from else ''}; final evaluation: {summary}; "
        f"model in {result.model_path}"
    )
    return 0


def _cmd_list(args: argparse.Namespace) -> int:
    from vicbench.benchmark import DEFAULT_ENV_IDS, builtin_suites
    from vicbench.benchmark.suite import builtin_sweeps
    from vicbench.metrics import METRICS
    from vicbench.policies import available_policies

    print(
        "policies:   "
        + ", ".join(available_policies())
        + "  (or pkg.module:ClassName, path/to/file.py:ClassName; NAME+shield: shielded)"
    )
    print("suites:     " + ", ".join(builtin_suites()) + "  (vicbench run --suite NAME, or a YAML file)")
    print("sweeps:     " + ", ".join(builtin_sweeps()) + "  (vicbench run --sweep NAME, or a YAML file)")
    print("conditions: " + ", ".join(f"{c} -> {e}" for c, e in DEFAULT_ENV_IDS.items()))
    print("metrics:    " + ", ".join(f"{m.name} [{m.unit}]" for m in METRICS))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``vicbench`` console script; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    # The commands run many episodes (and workers): a cold kernel cache is compiled up front, in the foreground,
    # not behind interpreted kernels (vicbench.kernels.tiers); a user's VICBENCH_COMPILE wins.
    os.environ.setdefault("VICBENCH_COMPILE", "foreground")
    try:
        return int(args.func(args))
    except VicbenchError as exc:
        print(f"vicbench: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    except OSError as exc:  # a full disk, a read-only file system...: named, never a traceback
        where = f" {exc.filename!r}" if getattr(exc, "filename", None) else ""
        print(f"vicbench: error: cannot read or write{where} ({exc.strerror or exc})", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("vicbench: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
