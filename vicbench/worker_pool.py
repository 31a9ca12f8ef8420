"""Local worker processes that outlive the episodes that crash them and die with their parent.

:class:`LocalProcessPool` runs a picklable ``job(task, *args) -> row`` on
``workers`` processes, one task per process at a time, so it always knows
which task a process was running:

* a process that dies (``os._exit``, a segfault, the OOM killer) costs only
  its own task: the task is retried once in a fresh process, and if it kills
  that one too, ``on_crash(task, reason)`` turns it into a failed row; the
  pool replaces the process and the run goes on;
* a worker exits as soon as its parent is gone (``PR_SET_PDEATHSIG`` on
  Linux, and a watchdog thread polling the parent's pid everywhere), so a
  SIGKILL of the parent leaves no orphan behind; workers ignore SIGINT (the
  parent stops them).

Each worker is a fresh interpreter (``python -c``, POSIX pipes) that imports
only this module and what the tasks need, never the parent's ``__main__``.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import multiprocessing.connection
import os
import signal
import subprocess
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from vicbench.errors import VicbenchError

__all__ = ["MAX_ATTEMPTS", "LocalProcessPool", "describe_exit"]

MAX_ATTEMPTS: int = 2
"""Runs of a task whose process died before it becomes a failed row (the first run and one retry)."""

_PARENT_POLL_S = 0.5

_ARM_DEATH_SIGNAL = (
    "import sys\n"
    "if sys.platform.startswith('linux'):\n"
    "    try:\n"
    "        import ctypes, signal\n"
    "        ctypes.CDLL(None).prctl(1, int(signal.SIGKILL), 0, 0, 0)\n"
    "    except Exception:\n"
    "        pass"
)
"""Source run first in a worker: ``PR_SET_PDEATHSIG`` = SIGKILL (Linux), so the kernel kills it with its parent."""


def _die_with_parent(parent_pid: int) -> None:
    if sys.platform.startswith("linux"):
        with contextlib.suppress(Exception):
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG

    def watch() -> None:
        while True:
            if os.getppid() != parent_pid:
                os._exit(1)
            time.sleep(_PARENT_POLL_S)

    if os.getppid() != parent_pid:
        os._exit(1)
    threading.Thread(target=watch, name="vicbench-parent-watch", daemon=True).start()


def _worker_main(read_fd: int, write_fd: int, parent_pid: int) -> None:
    """Entry point of a worker process: run jobs received on ``read_fd`` until ``None`` or EOF."""
    _die_with_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    inbox = multiprocessing.connection.Connection(read_fd, writable=False)
    outbox = multiprocessing.connection.Connection(write_fd, readable=False)
    try:
        sys.path[:] = inbox.recv()
    except (EOFError, OSError):
        return
    while True:
        try:
            msg = inbox.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        job, task, args = msg
        try:
            reply = ("row", job(task, *args))
        except Exception as exc:
            reply = ("error", f"{type(exc).__name__}: {exc}")
        except SystemExit as exc:
            reply = ("error", f"SystemExit({exc.code!r}) outside the episode")
        try:
            outbox.send(reply)
        except (OSError, ValueError):
            return


def describe_exit(exitcode: int | None) -> str:
    """``killed by SIGKILL`` / ``exit code 3`` for a process's exit code."""
    if exitcode is None:
        return "unknown exit"
    if exitcode < 0:
        try:
            return f"killed by {signal.Signals(-exitcode).name}"
        except ValueError:
            return f"killed by signal {-exitcode}"
    return f"exit code {exitcode}"


@dataclass
class _Worker:
    process: subprocess.Popen[bytes]
    inbox: multiprocessing.connection.Connection  # parent -> worker
    conn: multiprocessing.connection.Connection  # worker -> parent; EOF when the worker dies
    task: Any = None


class LocalProcessPool:
    """``workers`` local processes running ``job(task, *args)``; see the module doc.

    Args:
        workers: number of processes (>= 1).
        start_method: kept for the suite's ``start_method`` field; every worker is a fresh interpreter.
        max_attempts: runs of a task whose process died before ``on_crash`` is called.
    """

    def __init__(self, workers: int, start_method: str = "spawn", *, max_attempts: int = MAX_ATTEMPTS) -> None:
        self.workers = int(workers)
        self.max_attempts = int(max_attempts)
        self.start_method = start_method
        self._pool: list[_Worker] = []
        self.restarts = 0

    def _spawn(self) -> _Worker:
        # A fresh interpreter running this module (never the parent's __main__, which may lack a
        # ``if __name__ == "__main__"`` guard), talking over two pipes.
        to_child_r, to_child_w = os.pipe()
        to_parent_r, to_parent_w = os.pipe()
        # The parent-death signal is armed before anything is imported (importing vicbench takes seconds).
        code = (
            f"{_ARM_DEATH_SIGNAL}\n"
            "from vicbench.worker_pool import _worker_main\n"
            f"_worker_main({to_child_r}, {to_parent_w}, {os.getpid()})"
        )
        try:
            proc = subprocess.Popen(
                [sys.executable, "-c", code], pass_fds=(to_child_r, to_parent_w), stdin=subprocess.DEVNULL
            )
        finally:
            os.close(to_child_r)
            os.close(to_parent_w)
        inbox = multiprocessing.connection.Connection(to_child_w, readable=False)
        conn = multiprocessing.connection.Connection(to_parent_r, writable=False)
        inbox.send(list(sys.path))
        return _Worker(proc, inbox, conn)

    def pids(self) -> list[int]:
        """Process ids of the live workers."""
        return [w.process.pid for w in self._pool if w.process.poll() is None]

    def run(
        self,
        tasks: Sequence[Any],
        job: Callable[..., dict[str, Any]],
        args: tuple[Any, ...],
        *,
        key: Callable[[Any], str],
        on_done: Callable[[Any, dict[str, Any]], None],
        on_crash: Callable[[Any, str], dict[str, Any]],
        on_running: Callable[[int], None] | None = None,
    ) -> None:
        """Run every task; ``on_done(task, row)`` in this process as each finishes (crashes included).

        Raises:
            VicbenchError: ``job`` itself raised in a worker (not the episode: e.g. its files cannot be saved).
        """
        queue = deque(tasks)
        attempts: dict[str, int] = {}
        try:
            self._pool = [self._spawn() for _ in range(min(self.workers, len(queue)))]
            while queue or any(w.task is not None for w in self._pool):
                for w in self._pool:
                    if w.task is None and queue:
                        w.task = queue.popleft()
                        with contextlib.suppress(OSError):  # a dead worker shows up as EOF below
                            w.inbox.send((job, w.task, args))
                if on_running is not None:
                    on_running(sum(1 for w in self._pool if w.task is not None))
                waitables = [w.conn for w in self._pool]
                ready = set(multiprocessing.connection.wait(waitables, timeout=_PARENT_POLL_S))
                for i, w in enumerate(self._pool):
                    if w.conn not in ready:
                        continue
                    reply = None
                    with contextlib.suppress(EOFError, OSError):
                        reply = w.conn.recv()
                    if reply is not None:
                        task, w.task = w.task, None
                        kind, payload = reply
                        if kind != "row":
                            raise VicbenchError(f"{key(task)}: the worker could not run it ({payload})")
                        on_done(task, payload)
                        continue
                    task = w.task
                    try:
                        exitcode = w.process.wait(timeout=10.0)
                    except subprocess.TimeoutExpired:
                        w.process.kill()
                        exitcode = w.process.wait()
                    reason = describe_exit(exitcode)
                    w.conn.close()
                    w.inbox.close()
                    self._pool[i] = self._spawn()  # the pool is rebuilt around the dead process
                    self.restarts += 1
                    if task is None:
                        continue
                    attempts[key(task)] = attempts.get(key(task), 0) + 1
                    if attempts[key(task)] < self.max_attempts:
                        queue.appendleft(task)
                    else:
                        on_done(task, on_crash(task, f"{reason}, {attempts[key(task)]} times"))
        finally:
            self.close()

    def close(self) -> None:
        """Stop every worker (politely, then by force) and wait for them."""
        for w in self._pool:
            with contextlib.suppress(OSError, ValueError):
                if w.task is None:
                    w.inbox.send(None)
            with contextlib.suppress(OSError):
                w.inbox.close()
            if w.task is not None:
                with contextlib.suppress(OSError):
                    w.process.terminate()
        deadline = time.monotonic() + 2.0
        for w in self._pool:
            try:
                w.process.wait(timeout=max(0.05, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                w.process.kill()
                w.process.wait()
            with contextlib.suppress(OSError):
                w.conn.close()
        self._pool = []
