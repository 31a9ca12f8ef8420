"""Execution backends: where the episodes of a run execute, behind one interface.

* :class:`LocalBackend` (``--backend local``, the default): in-process for
  one worker, else a :class:`~vicbench.worker_pool.LocalProcessPool`
  (one task per process, a dead process costs only its task, retried once).
* :class:`RayBackend` (``--backend ray``): one Ray task per episode, on a
  running cluster (``address="ray://head:10001"``, ``"auto"`` or
  ``"HOST:6379"``) or on a local Ray started on demand with ``workers``
  CPUs and shut down at the end. Tasks return the episode's outcome and the
  driver writes the files, so the cluster's nodes need no shared disk (they
  need vicbench installed). A worker process that dies costs only the
  episode it was running: Ray runs that task again once
  (``max_retries=1``); if it dies again the episode is an ``env_error`` row
  and the run goes on.

Every backend runs the same :class:`~vicbench.benchmark.episode_task.EpisodeTask`
objects through :func:`~vicbench.benchmark.episode.run_episode` (a fresh
``gym.make`` and ``reset(seed=...)`` each), so the episode table does not
depend on the backend nor on the number of workers.

A backend's :meth:`Backend.run` calls ``done(task, row)`` in the calling
process as each episode finishes, after its files are saved (atomically), in
completion order; ``running(n)`` reports how many episodes are executing.
The pieces every backend shares: :func:`run_and_save` (run one episode and
save its files; the picklable unit of work of a worker process) and
:func:`crash_row` (the failed row of an episode whose process died).
The runner (:func:`~vicbench.benchmark.runner.run_suite`) only calls a
backend; nothing here imports the runner.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import socket
import sys
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Protocol

from vicbench.benchmark.episode import EpisodeOutcome, empty_row, run_episode
from vicbench.benchmark.episode_task import EpisodeTask
from vicbench.benchmark.store import save_episode
from vicbench.errors import ConfigError, VicbenchError
from vicbench.validation import check_count
from vicbench.worker_pool import LocalProcessPool

__all__ = [
    "BACKENDS",
    "Backend",
    "EpisodeDone",
    "LocalBackend",
    "RayBackend",
    "crash_row",
    "make_backend",
    "run_and_save",
]

BACKENDS: tuple[str, ...] = ("local", "ray")
"""Names accepted by ``--backend`` and :func:`make_backend`."""

EpisodeDone = Callable[[EpisodeTask, dict[str, Any]], None]
"""``done(task, row)``: one episode finished and its files are saved."""


class Backend(Protocol):
    """Runs episodes and reports each one as it finishes."""

    name: ClassVar[str]

    def run(
        self, tasks: Sequence[EpisodeTask], run_dir: Path, done: EpisodeDone, running: Callable[[int], None]
    ) -> None:
        """Run every task, save its files under ``run_dir`` and call ``done`` for it; ``running(n)`` reports load."""
        ...


def run_and_save(task: EpisodeTask, run_dir: str) -> dict[str, Any]:
    """Run one episode and save its files; return its row. The unit of work of every local executor."""
    outcome = run_episode(task)
    save_episode(run_dir, outcome)
    return outcome.row


def crash_row(task: EpisodeTask, run_dir: str, reason: str) -> dict[str, Any]:
    """Save and return the failed row of ``task`` whose process died (``env_error``, the reason in ``error``)."""
    row = empty_row(task)
    row["status"] = "env_error"
    row["error"] = (
        f"the worker process running this episode died ({reason}); the episode was retried once in a fresh "
        "process; a policy or env that calls os._exit or crashes the interpreter causes this"
    )
    save_episode(run_dir, EpisodeOutcome(task, row))
    return row


@dataclass(frozen=True)
class LocalBackend:
    """In-process (``workers == 1``) or a local process pool of ``workers`` processes.

    Attributes:
        workers: worker processes.
        start_method: ``"spawn"`` or ``"forkserver"``.
    """

    workers: int = 1
    start_method: str = "spawn"
    name: ClassVar[str] = "local"

    def __post_init__(self) -> None:
        check_count("workers", self.workers)

    def run(
        self, tasks: Sequence[EpisodeTask], run_dir: Path, done: EpisodeDone, running: Callable[[int], None]
    ) -> None:
        """Run ``tasks`` one after the other in this process (one worker or one task), else on the pool."""
        todo = list(tasks)
        if self.workers == 1 or len(todo) == 1:
            for task in todo:
                running(1)
                try:
                    row = run_and_save(task, str(run_dir))
                except OSError as exc:  # as the pool reports it: the episode ran, its files cannot be saved
                    raise VicbenchError(
                        f"{task.key}: the episode's files cannot be saved in {str(run_dir)!r} ({exc.strerror or exc})"
                    ) from exc
                running(0)
                done(task, row)
            return
        LocalProcessPool(self.workers, self.start_method).run(
            todo,
            run_and_save,
            (str(run_dir),),
            key=lambda t: t.key,
            on_done=done,
            on_crash=lambda task, reason: crash_row(task, str(run_dir), reason),
            on_running=running,
        )


def _resolve(value: Any, cwd: Path) -> Any:
    if isinstance(value, str):
        looks_like_a_file = "." in value or "/" in value
        if looks_like_a_file and not os.path.isabs(value) and len(value) < 4096 and "\0" not in value:
            candidate = cwd / value
            try:
                if candidate.exists():
                    return str(candidate)
            except (OSError, ValueError):
                return value
        return value
    if isinstance(value, dict):
        return {k: _resolve(v, cwd) for k, v in value.items()}
    if isinstance(value, list):
        return [_resolve(v, cwd) for v in value]
    return value


def resolve_task_paths(task: EpisodeTask, cwd: Path) -> EpisodeTask:
    """``task`` with every relative file name (env kwargs, policy parameters, a ``file.py:Class`` policy)
    made absolute against ``cwd`` (names of files that exist there; everything else unchanged)."""
    from vicbench.benchmark.suite import PolicySpec

    name = task.policy.name
    module, sep, attr = name.rpartition(":")
    if sep and (module.endswith(".py") or "/" in module) and not os.path.isabs(module) and (cwd / module).exists():
        name = f"{cwd / module}:{attr}"
    policy = PolicySpec(name, _resolve(task.policy.params, cwd), label=task.policy.label)
    return dataclasses.replace(task, policy=policy, env_kwargs=_resolve(task.env_kwargs, cwd))


def _package_dir() -> str:
    import vicbench

    return str(Path(vicbench.__file__).resolve().parent)


def ray_episode(task: EpisodeTask, driver_package: str | None = None) -> EpisodeOutcome:
    """The body of a Ray task: run the episode and return its outcome (the driver saves it).

    ``driver_package`` is the folder of the driver's ``vicbench``: a worker that imported another copy
    (another checkout first on its path, another install) refuses with an ``env_error`` naming both,
    rather than silently running other code than the driver's.
    """
    here = _package_dir()
    if driver_package is not None and here != driver_package:
        row = empty_row(task)
        row.update(
            status="env_error",
            error=(
                f"the Ray worker imported vicbench from {here}, the driver from {driver_package}: not the same "
                "code; install the driver's vicbench where the workers run, or start the run from a folder that "
                "does not hold another vicbench checkout"
            ),
        )
        return EpisodeOutcome(task, row)
    return run_episode(task)


def _failed_outcome(task: EpisodeTask, exc: BaseException) -> EpisodeOutcome:
    """The row of an episode whose Ray task failed for another reason than a dead worker."""
    row = empty_row(task)
    row.update(status="env_error", error=f"ray task failed ({type(exc).__name__}: {' '.join(str(exc).split())[:200]})")
    return EpisodeOutcome(task, row, traceback=str(exc))


PROBE_TIMEOUT_S: float = 5.0
"""Seconds :meth:`RayBackend.preflight` waits for a cluster address to accept a connection."""


def _import_ray() -> Any:
    try:
        import ray
    except ImportError as exc:
        raise ConfigError(
            "backend: 'ray' needs the ray extra (pip install 'vicbench[ray]'); ray is not importable here"
        ) from exc
    return ray


def _driver_pythonpath() -> str:
    """``PYTHONPATH`` for locally started Ray workers: the driver's own source folders, then the old value.

    Only folders outside the interpreter and outside any ``site-packages``/``dist-packages`` are added:
    putting a site folder on ``PYTHONPATH`` would reorder the workers' packages (and their editable-install
    finders) ahead of the environment's own. A folder that holds a ``vicbench`` other than the driver's
    (a checkout beside an installed package) is left out, so the workers import the driver's code.
    """
    import vicbench

    prefixes = {os.path.realpath(p) for p in (sys.prefix, sys.base_prefix, sys.exec_prefix)}
    ours = os.path.realpath(os.path.dirname(vicbench.__file__))
    entries = []
    for p in sys.path:
        full = os.path.realpath(p or os.getcwd())
        parts = set(Path(full).parts)
        if "site-packages" in parts or "dist-packages" in parts or full.endswith(".zip"):
            continue
        other = os.path.join(full, "vicbench")
        if os.path.isdir(other) and os.path.realpath(other) != ours:
            continue  # a folder holding another vicbench (e.g. a checkout) would shadow the driver's on the workers
        if os.path.isdir(full) and not any(full == pre or full.startswith(pre + os.sep) for pre in prefixes):
            entries.append(full)
    old = os.environ.get("PYTHONPATH", "")
    return os.pathsep.join(dict.fromkeys([*entries, *(e for e in old.split(os.pathsep) if e)]))


@dataclass(frozen=True)
class RayBackend:
    """Episodes as Ray tasks, one CPU each.

    Attributes:
        address: a running cluster (``"auto"``, ``"HOST:6379"``, ``"ray://HOST:10001"``); ``None`` starts a
            local Ray with ``workers`` CPUs (or uses the one already initialised in this process).
        workers: CPUs of the local Ray started on demand (ignored with ``address``).
        max_retries: times Ray reruns an episode whose worker process died (1: retried once).
    """

    address: str | None = None
    workers: int = 2
    max_retries: int = 1
    name: ClassVar[str] = "ray"

    def __post_init__(self) -> None:
        check_count("workers", self.workers)
        if self.address is not None and (not isinstance(self.address, str) or not self.address.strip()):
            raise ConfigError(f"address: expected a Ray address such as 'auto' or 'HOST:6379', got {self.address!r}")
        check_count("max_retries", self.max_retries, low=0)

    def preflight(self) -> None:
        """Before anything is written: Ray importable, and a cluster ``address`` reachable (within seconds).

        ``ray.init`` retries an unreachable address for minutes; a TCP probe of ``HOST:PORT`` (``ray://``
        client addresses too) fails at once instead, naming the address. ``auto`` is left to Ray.
        """
        _import_ray()
        if self.address is None or self.address.strip() == "auto":
            return
        text = self.address.strip()
        target = text.split("://", 1)[1] if "://" in text else text
        host, sep, port = target.rpartition(":")
        if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
            raise ConfigError(f"address: expected 'auto', 'HOST:PORT' or 'ray://HOST:PORT', got {self.address!r}")
        try:
            with socket.create_connection((host.strip("[]"), int(port)), timeout=PROBE_TIMEOUT_S):
                pass
        except OSError as exc:
            raise VicbenchError(
                f"backend ray: cannot reach a Ray cluster at {self.address!r} ({exc.strerror or exc}); nothing "
                "was written. Start it (ray start --head) or check --address"
            ) from None

    def _connect(self, ray: Any) -> bool:
        """Initialise Ray if needed; return whether this call started it (and must shut it down)."""
        if ray.is_initialized():
            return False
        kwargs: dict[str, Any] = {"include_dashboard": False, "logging_level": logging.WARNING}
        try:
            if self.address is not None:
                ray.init(address=self.address, **kwargs)
            else:
                old = os.environ.get("PYTHONPATH")
                os.environ["PYTHONPATH"] = _driver_pythonpath()  # workers import what the driver can
                try:
                    # Ray puts the driver's working directory first on its workers' path unless the job has a
                    # working_dir: an empty one keeps a source checkout in the cwd from replacing the package the
                    # driver imported (relative file names are resolved on the driver, so nothing is lost).
                    with tempfile.TemporaryDirectory(prefix="vicbench-ray-") as empty:
                        ray.init(address="local", num_cpus=self.workers, runtime_env={"working_dir": empty}, **kwargs)
                finally:
                    if old is None:
                        os.environ.pop("PYTHONPATH", None)
                    else:
                        os.environ["PYTHONPATH"] = old
        except Exception as exc:
            where = self.address or f"a local Ray with {self.workers} CPU(s)"
            raise VicbenchError(f"backend ray: cannot start or reach {where} ({type(exc).__name__}: {exc})") from exc
        return True

    def run(
        self, tasks: Sequence[EpisodeTask], run_dir: Path, done: EpisodeDone, running: Callable[[int], None]
    ) -> None:
        """Submit every task, then save and report each outcome as it arrives."""
        ray = _import_ray()
        from ray.exceptions import NodeDiedError, ObjectLostError, RayError, TaskCancelledError, WorkerCrashedError

        lost_errors = (WorkerCrashedError, NodeDiedError, ObjectLostError)

        started = self._connect(ray)
        remote = ray.remote(num_cpus=1, max_retries=self.max_retries)(ray_episode)
        refs: dict[Any, EpisodeTask] = {}
        pending: list[Any] = []
        cwd = Path.cwd()
        try:
            capacity = max(1, int(ray.cluster_resources().get("CPU", 1)))
            # Workers run elsewhere (another directory, another machine): relative file names are resolved
            # here, on the driver, as a local run resolves them; the saved task keeps the names as written.
            package = _package_dir()
            refs = {remote.remote(resolve_task_paths(task, cwd), package): task for task in tasks}
            pending = list(refs)
            running(min(capacity, len(pending)))
            while pending:
                ready, pending = ray.wait(pending, num_returns=1, timeout=0.5)
                for ref in ready:
                    task = refs[ref]
                    try:
                        outcome = ray.get(ref)
                    except TaskCancelledError:
                        raise
                    except lost_errors as exc:  # the worker died on the first try and on the retry
                        done(task, crash_row(task, str(run_dir), f"Ray: {type(exc).__name__}"))
                        continue
                    except RayError as exc:
                        outcome = _failed_outcome(task, exc)
                    outcome = dataclasses.replace(outcome, task=task)
                    save_episode(run_dir, outcome)
                    done(task, outcome.row)
                running(min(capacity, len(pending)))
        finally:
            for ref in pending:
                try:
                    ray.cancel(ref, force=True)
                except Exception:
                    pass
            if started:
                ray.shutdown()


def make_backend(
    name: str, *, workers: int = 1, address: str | None = None, start_method: str = "spawn"
) -> LocalBackend | RayBackend:
    """The backend called ``name`` (one of :data:`BACKENDS`).

    Raises:
        ConfigError: unknown name, bad ``workers``, or ``address`` given to the local backend.
    """
    if name == "local":
        if address is not None:
            raise ConfigError("address: only the ray backend connects to a cluster (use --backend ray)")
        return LocalBackend(workers=workers, start_method=start_method)
    if name == "ray":
        return RayBackend(address=address, workers=workers)
    raise ConfigError(f"backend: {name!r} is not one of {', '.join(BACKENDS)}")
