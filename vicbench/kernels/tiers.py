"""Which kernels run in this process: compiled (numba), or interpreted while a cold cache fills in the background.

numba compiles the environment's kernels once per install (~20-30 s on a 2-core machine). Rather than make the
first ``gym.make`` + ``step`` of an install wait for that, an environment made on a cold kernel cache
(:func:`prepare`) starts one background process that compiles them into the cache
(``python -m vicbench.benchmark.warmup``) and runs the kernels *interpreted* meanwhile
(:mod:`vicbench.kernels.interpreted`: their own source under CPython, the compiled code's bits, milliseconds a
tick). When the background compile has finished, this process switches to the compiled kernels (loaded from
the cache), between two kernel calls: the numbers are the same either way, only the speed changes.

Python code calls kernels through :func:`kernels` (``kern = kernels("impedance")``; ``kern.impedance_tick(...)``),
a namespace whose attributes are the compiled module's or the interpreted twin's; kernels calling kernels are
untouched (compiled code calls compiled code).

``VICBENCH_COMPILE`` chooses: ``background`` (the default) or ``foreground`` (compile in this process at the
first call, as numba does). The command line sets ``foreground`` unless the user set it (``vicbench run``
compiles up front, before its workers start). Without a writable cache (``jit.CACHE_DIR`` is None) every
process compiles for itself: foreground.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import site
import subprocess
import sys
import threading
import time
import types
from collections.abc import Iterable, Iterator
from pathlib import Path

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None  # type: ignore[assignment]

from vicbench.errors import ConfigError
from vicbench.kernels import jit, mujoco_api
from vicbench.kernels.interpreted import MODULES, interpreted

__all__ = [
    "COMPILED",
    "DONE_FILE",
    "ENV_KERNELS",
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
"""How long a process waits for the background compile before it compiles for itself."""
BACKGROUND_SECONDS = 50
"""What the background compile takes on a 2-core machine, for its message: ``experiments/bench_env.py``'s
``cold_compiled_after_s`` (45-48 s, docs/performance.md), rounded up."""
LOCK_GRACE_S = 20.0
"""How long a process that watches another's compile (no process of its own to watch) waits for the compile's
lock to be taken before it concludes that none runs."""

ENV_KERNELS = (
    *(f"env_tick.{name}" for name in ("observe", "observation", "start_decision")),
    *(
        ("env_tick.control_step",)
        if mujoco_api.AVAILABLE and mujoco_api.DATA_LAYOUT is not None
        else ("env_tick.control",)
    ),
    *(("env_tick.run_packed",) if mujoco_api.AVAILABLE and mujoco_api.DATA_LAYOUT is not None else ()),
    "observer.momentum",
    "rigid_body.rigid_body_terms",
)
"""The compiled entry points an episode calls (``module.function``): if one is not cached, the first episode
compiles, and the environment says so."""

_FACADES: dict[str, types.SimpleNamespace] = {}
_LOCK = threading.RLock()
_tier = COMPILED
_gave_up = False  # a background compile of this process did not finish: later environments compile here
_waiter: threading.Thread | None = None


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
        raise ConfigError(f"VICBENCH_COMPILE: {value!r} is not one of {', '.join(POLICIES)}")
    return value


def _done(cache: Path) -> bool:
    return (cache / DONE_FILE).is_file()


def _compiling(cache: Path) -> bool:
    """Whether another process holds the compile's lock (``warm.lock``) now."""
    if fcntl is None:  # pragma: no cover - not POSIX
        return False
    try:
        fd = os.open(cache / LOCK_FILE, os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0), 0o644)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return True
    finally:
        os.close(fd)  # releases it when taken
    return False


def _child_env(cache: Path) -> dict[str, str]:
    """This process's environment for the background compile, pinned to this package and this cache.

    The package's folder as this process imported it (not resolved: numba keys its cache entries by the
    source's path as imported), first on ``PYTHONPATH`` unless it is a site-packages folder (already there)."""
    env = dict(os.environ, VICBENCH_COMPILE="foreground", NUMBA_CACHE_DIR=str(cache.parent))
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    site_dirs = {os.path.abspath(p) for p in (*site.getsitepackages(), site.getusersitepackages())}
    if root not in site_dirs:
        env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def prepare(names: Iterable[str]) -> str:
    """Called where an environment is made: what its kernels ``names`` (``"module.function"``) will run as.

    Cached: compiled (``"compiled"``). Cold with the ``background`` policy and a writable cache: start the
    background compile (unless one runs), say so on stderr, run interpreted until it ends
    (``"interpreted"``). Otherwise say that the first call compiles (``"foreground"``).
    """
    names = tuple(names)
    cache = jit.CACHE_DIR
    chosen = policy()  # checked whatever the cache holds
    with _LOCK:
        if _tier == INTERPRETED:
            return INTERPRETED
        if cache is None or jit.cached(*names) or _done(cache) or chosen == "foreground" or _gave_up:
            return COMPILED if jit.announce_compile(names) is False else "foreground"
        process = None
        if not _compiling(cache):  # else another process compiles: watch its marker
            try:
                if not sys.executable:
                    raise OSError("no Python executable to start (sys.executable is empty)")
                with open(cache / LOG_FILE, "ab") as log:  # the child's output, kept if it fails
                    # -P: not the current folder first (another checkout there would compile another cache)
                    process = subprocess.Popen(
                        [sys.executable, "-P", "-m", "vicbench.benchmark.warmup", "--background"],
                        stdin=subprocess.DEVNULL, stdout=log, stderr=log, start_new_session=True,
                        env=_child_env(cache),
                    )  # fmt: skip
            except (OSError, ValueError) as exc:  # no interpreter, a full disk: compile here, as numba does
                print(f"vicbench: cannot start the background compile ({exc}); compiling here", file=sys.stderr)
                return COMPILED if jit.announce_compile(names) is False else "foreground"
        use_interpreted()
        print(
            f"vicbench: compiling kernels in the background, once per install, ~{BACKGROUND_SECONDS} s "
            f"(cache: {cache}); until then they run interpreted: the same numbers, about a hundred times slower",
            file=sys.stderr,
            flush=True,
        )
        _start_waiter(cache, process)
        return INTERPRETED


def _start_waiter(cache: Path, process: subprocess.Popen[bytes] | None) -> None:
    global _waiter
    _waiter = threading.Thread(target=_wait_for, args=(cache, process), name="vicbench-kernels", daemon=True)
    _waiter.start()


def _wait_for(cache: Path, process: subprocess.Popen[bytes] | None, limit: float = WAIT_LIMIT_S) -> None:
    """Wait for the background compile (its process, or another process's lock and marker), then switch."""
    global _gave_up
    start = time.monotonic()
    while not _done(cache):
        waited = time.monotonic() - start
        if waited > limit:
            break
        if process is not None and process.poll() is not None:
            break
        if process is None and waited > LOCK_GRACE_S and not _compiling(cache):
            break  # nobody compiles (the compile died without its marker)
        time.sleep(0.2)
    if process is not None:  # reap it (it ends right after its marker); one that hangs is stopped
        try:
            process.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
    if not _done(cache):
        _gave_up = True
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
    global _LOCK
    _LOCK = threading.RLock()  # the parent's may have been held by its waiter at the fork
    if _tier == INTERPRETED and jit.CACHE_DIR is not None:
        _start_waiter(jit.CACHE_DIR, None)


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_after_fork_in_child)
