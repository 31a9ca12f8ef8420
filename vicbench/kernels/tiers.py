"""Which kernels run in this process: compiled (numba), or interpreted while a cold cache fills in the background.

numba compiles the environment's kernels once per install (~20-30 s on a 2-core machine). Rather than make the
first ``gym.make`` + ``step`` of an install wait for that, an environment made on a cold kernel cache
(:func:`prepare`) starts one background process that compiles them into the cache
(``python -m vicbench.envs.warmup``) and runs the kernels *interpreted* meanwhile
(:mod:`vicbench.kernels.interpreted`: their own source under CPython, the compiled code's bits, milliseconds a
tick). When the background compile has finished, this process switches to the compiled kernels (loaded from
the cache), between two kernel calls: the numbers are the same either way, only the speed changes.

Python code calls kernels through :func:`kernels` (``kern = kernels("impedance")``; ``kern.impedance_tick(...)``),
a namespace whose attributes are the compiled module's or the interpreted twin's; kernels calling kernels are
untouched (compiled code calls compiled code).

``VICBENCH_COMPILE`` chooses: ``background`` (the default) or ``foreground`` (compile in this process at the
first call, as numba does; ``vicbench run``/``teach``/``tune`` compile up front this way for their workers).
Without a writable cache (``jit.CACHE_DIR`` is None) every process compiles for itself: foreground.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import subprocess
import sys
import threading
import time
import types
from collections.abc import Iterable, Iterator
from pathlib import Path

from vicbench.kernels import jit
from vicbench.kernels.interpreted import MODULES, interpreted

__all__ = [
    "COMPILED",
    "DONE_FILE",
    "INTERPRETED",
    "POLICIES",
    "foreground",
    "kernels",
    "policy",
    "prepare",
    "tier",
    "use_compiled",
    "use_interpreted",
    "wait",
]

COMPILED = "compiled"
INTERPRETED = "interpreted"
POLICIES = ("background", "foreground")
DONE_FILE = "warm.done"
"""Written into the cache directory (atomically) by the background compile when it has compiled everything."""
LOCK_FILE = "warm.lock"
"""Held (``flock``) by the background compile while it runs: one at a time per cache."""
LOG_FILE = "warm.log"
"""The background compile's output (its error, if it failed)."""
WAIT_LIMIT_S = 900.0
"""How long a process that did not start the background compile itself waits for its marker before it
compiles for itself."""

_FACADES: dict[str, types.SimpleNamespace] = {}
_LOCK = threading.RLock()
_tier = COMPILED
_waiter: threading.Thread | None = None
_process: subprocess.Popen[bytes] | None = None


def _module_attrs(name: str) -> dict[str, object]:
    return dict(vars(importlib.import_module(f"vicbench.kernels.{name}")))


def kernels(name: str) -> types.SimpleNamespace:
    """The namespace Python code calls kernel module ``name`` through (e.g. ``"env_tick"``): the compiled
    module's attributes, or the interpreted twin's while :func:`tier` is ``"interpreted"``."""
    if name not in MODULES:
        raise ValueError(f"kernels: {name!r} is not a kernel module; one of {', '.join(MODULES)}")
    with _LOCK:
        facade = _FACADES.get(name)
        if facade is None:
            attrs = vars(interpreted(name)) if _tier == INTERPRETED else _module_attrs(name)
            facade = _FACADES[name] = types.SimpleNamespace(**attrs)
        return facade


def tier() -> str:
    """``"compiled"`` or ``"interpreted"``: what :func:`kernels` gives now."""
    return _tier


def _switch(to: str) -> None:
    global _tier
    with _LOCK:
        for name, facade in _FACADES.items():
            facade.__dict__.update(vars(interpreted(name)) if to == INTERPRETED else _module_attrs(name))
        _tier = to


def use_interpreted() -> None:
    """Run every kernel called through :func:`kernels` interpreted (the same bits, far slower)."""
    _switch(INTERPRETED)


def use_compiled() -> None:
    """Run every kernel called through :func:`kernels` compiled (from the cache, or compiled at its first call)."""
    _switch(COMPILED)


_forced: list[str] = []


@contextlib.contextmanager
def foreground() -> Iterator[None]:
    """In the body, environments compile their kernels in this process (whatever ``VICBENCH_COMPILE`` says)."""
    _forced.append("foreground")
    try:
        yield
    finally:
        _forced.pop()


def policy() -> str:
    """``"background"`` (default) or ``"foreground"``: ``VICBENCH_COMPILE``, or :func:`foreground`'s."""
    if _forced:
        return _forced[-1]
    value = os.environ.get("VICBENCH_COMPILE", "background").strip().lower() or "background"
    if value not in POLICIES:
        raise ValueError(f"VICBENCH_COMPILE: {value!r} is not one of {', '.join(POLICIES)}")
    return value


def _done(cache: Path) -> bool:
    return (cache / DONE_FILE).is_file()


def prepare(names: Iterable[str]) -> str:
    """Called where an environment is made: what its kernels ``names`` (``"module.function"``) will run as.

    Cached: compiled (``"compiled"``). Cold with the ``background`` policy and a writable cache: start the
    background compile (unless one runs), say so on stderr, run interpreted until it ends
    (``"interpreted"``). Otherwise say that the first call compiles (``"foreground"``).
    """
    global _process, _waiter
    names = tuple(names)
    cache = jit.CACHE_DIR
    with _LOCK:
        if _tier == INTERPRETED:
            return INTERPRETED
        if cache is None or jit.cached(*names) or policy() == "foreground":
            return COMPILED if jit.announce_compile(names) is False else "foreground"
        with open(cache / LOG_FILE, "ab") as log:  # the child's output, kept if it fails
            _process = subprocess.Popen(
                [sys.executable, "-m", "vicbench.envs.warmup", "--background"],
                stdin=subprocess.DEVNULL, stdout=log, stderr=log, start_new_session=True,
                env=dict(os.environ, VICBENCH_COMPILE="foreground"),
            )  # fmt: skip
        use_interpreted()
        print(
            f"vicbench: compiling kernels in the background, once per install, ~{jit.COMPILE_SECONDS} s "
            f"(cache: {cache}); until then they run interpreted: the same numbers, about a hundred times slower",
            file=sys.stderr,
            flush=True,
        )
        _waiter = threading.Thread(target=_wait_for, args=(cache, _process), name="vicbench-kernels", daemon=True)
        _waiter.start()
        return INTERPRETED


def _wait_for(cache: Path, process: subprocess.Popen[bytes] | None) -> None:
    """Wait for the background compile (its process, or, in a forked child, its marker), then switch."""
    deadline = time.monotonic() + WAIT_LIMIT_S
    while not _done(cache):
        if process is not None and process.poll() is not None:
            break
        if process is None and time.monotonic() > deadline:
            break
        time.sleep(0.2)
    if not _done(cache):
        print(
            f"vicbench: the background compile did not finish (see {cache / LOG_FILE}); "
            "compiling the kernels in this process instead",
            file=sys.stderr,
            flush=True,
        )
    use_compiled()


def wait(timeout: float | None = None) -> bool:
    """Wait for this process's switch to compiled kernels (if a background compile runs); True once compiled."""
    waiter = _waiter
    if waiter is not None:
        waiter.join(timeout)
    return _tier == COMPILED


def _after_fork_in_child() -> None:
    """A forked child has the parent's tier but not its waiter thread: wait for the marker itself."""
    global _waiter, _process
    _process = None
    if _tier == INTERPRETED and jit.CACHE_DIR is not None:
        _waiter = threading.Thread(target=_wait_for, args=(jit.CACHE_DIR, None), name="vicbench-kernels", daemon=True)
        _waiter.start()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_after_fork_in_child)
