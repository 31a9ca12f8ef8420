"""Running a suite: every episode of it into one run folder, resumably, on a backend.

:func:`run_suite` checks the suite (policy names resolve, env ids are
registered), writes ``config.json``, skips the episodes already finished in
``RUN_DIR/episodes/`` (same fingerprint), runs the others and finally writes
the tables and figures (:func:`~vicbench.benchmark.report.write_report`).

Each episode is a fresh ``gym.make`` + ``env.reset(seed=seed)``, so results
do not depend on the number of workers nor on the order episodes run in.

Where the episodes execute is the backend's business
(:mod:`~vicbench.benchmark.backends`: the serial loop, the local process
pool, Ray); the runner only decides which episodes to run, calls the
backend and counts what comes back.
:func:`~vicbench.benchmark.run_folder.claim_run_folder` guards and locks the
run folder.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vicbench.benchmark.backends import Backend, LocalBackend
from vicbench.benchmark.environments import resolve_env_id
from vicbench.benchmark.episode_task import EpisodeTask, suite_tasks
from vicbench.benchmark.progress import EpisodeProgress
from vicbench.benchmark.report import Report, write_config, write_report
from vicbench.benchmark.run_folder import claim_run_folder
from vicbench.benchmark.store import episode_state
from vicbench.benchmark.suite import SuiteConfig
from vicbench.policies.registry import resolve_policy
from vicbench.validation import check_count

__all__ = [
    "EpisodeCallback",
    "SuiteResult",
    "check_suite",
    "run_suite",
    "sigterm_as_interrupt",
]

EpisodeCallback = Callable[[dict[str, Any]], None]
"""Called in the main process with each finished episode's row (after its files are saved)."""


@dataclass
class SuiteResult:
    """Outcome of :func:`run_suite`.

    Attributes:
        run_dir: the run directory.
        ran: keys of the episodes run now.
        skipped: keys of the episodes found finished and not rerun.
        failed: keys of the episodes (run now or before) whose status is not ok.
        damaged: one line per damaged episode file found (naming it); those episodes were rerun.
        report: the tables and figures written (``None`` with ``report=False``).
    """

    run_dir: Path
    ran: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    failed: list[str] = field(default_factory=list)
    damaged: list[str] = field(default_factory=list)
    report: Report | None = None


def check_suite(suite: SuiteConfig) -> None:
    """Fail fast: every policy name resolves and every condition's env id is registered (``ConfigError``)."""
    for p in suite.policies:
        resolve_policy(p.name)
    for c in suite.conditions:
        resolve_env_id(suite.env_id(c))


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """Within the body, SIGTERM (what ``timeout`` and ``kill`` send) raises ``KeyboardInterrupt`` like SIGINT."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt(f"signal {signal.Signals(signum).name}")

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def run_suite(
    suite: SuiteConfig,
    run_dir: str | Path,
    *,
    workers: int | None = None,
    progress: bool = True,
    report: bool = True,
    retry_failed: bool = False,
    on_episode: EpisodeCallback | None = None,
    backend: Backend | None = None,
    before_episodes: Callable[[], None] | None = None,
) -> SuiteResult:
    """Run every episode of ``suite`` into ``run_dir``, resuming what is already there.

    Args:
        suite: the suite.
        run_dir: output directory (created if needed).
        workers: worker processes, overriding ``suite.workers`` (1 = in-process).
        progress: show the progress bar on stderr.
        report: write the tables and figures at the end.
        retry_failed: rerun finished episodes whose status is not ok (default: keep them).
        on_episode: callback run after each episode is saved (may raise, e.g.
            ``KeyboardInterrupt``, to stop the run: saved episodes are kept).
        backend: where the episodes run (:mod:`~vicbench.benchmark.backends`); default a
            :class:`~vicbench.benchmark.backends.LocalBackend` with ``workers`` processes.
        before_episodes: called once, after the suite and the folder are checked and only if episodes are
            to run (the command line compiles the kernels there, so a bad input fails at once).

    SIGTERM is handled like SIGINT (``KeyboardInterrupt``: workers stopped, saved episodes kept).

    Returns:
        The :class:`SuiteResult`.

    Raises:
        ConfigError: a policy name or env id does not resolve; ``run_dir`` is a file, a non-empty
            folder that is not a run folder, a folder of another configuration, or in use by another run.
    """
    n_workers = check_count("workers", suite.workers if workers is None else workers)
    check_suite(suite)
    preflight = getattr(backend, "preflight", None)
    if callable(preflight):  # e.g. an unreachable Ray address: refused before the folder is touched
        preflight()
    with sigterm_as_interrupt(), claim_run_folder(run_dir, suite) as inputs:
        return _run(
            suite,
            Path(run_dir),
            inputs,
            n_workers,
            progress,
            report,
            retry_failed,
            on_episode,
            backend,
            before_episodes,
        )


def _run(
    suite: SuiteConfig,
    run_dir: Path,
    inputs: dict[str, str],
    n_workers: int,
    progress: bool,
    report: bool,
    retry_failed: bool,
    on_episode: EpisodeCallback | None,
    backend: Backend | None,
    before_episodes: Callable[[], None] | None = None,
) -> SuiteResult:
    write_config(run_dir, suite.replace(workers=n_workers), inputs)
    result = SuiteResult(run_dir)
    todo: list[EpisodeTask] = []
    for task in suite_tasks(suite):
        stored, damaged = episode_state(run_dir, task)
        if damaged:
            result.damaged.append(damaged)
        if stored is None or (retry_failed and stored.row["status"] != "ok"):
            todo.append(task)
        else:
            result.skipped.append(task.key)
            if stored.row["status"] != "ok":
                result.failed.append(task.key)

    if todo and before_episodes is not None:
        before_episodes()
    with EpisodeProgress(len(todo) + len(result.skipped), len(result.skipped), enabled=progress) as bar:

        def done(task: EpisodeTask, row: dict[str, Any]) -> None:
            ok = row["status"] == "ok"
            result.ran.append(task.key)
            if not ok:
                result.failed.append(task.key)
            bar.episode_done(ok)
            if on_episode is not None:
                on_episode(row)

        if todo:
            runner_backend = backend if backend is not None else LocalBackend(n_workers, suite.start_method)
            runner_backend.run(todo, run_dir, done, bar.set_running)
    if report:
        result.report = write_report(run_dir, suite=suite)
    return result
