"""The one place vicbench compiles with numba: ``@kernel`` = ``numba.njit`` with a robust on-disk cache.

Compiled code is cached (``cache=True``), so only the first process on a
machine pays the JIT. Two things make the cache robust:

* Its directory is named after a digest of every source file of
  :mod:`vicbench.kernels` (and the numba/numpy versions). numba checks only
  the stamp of the file that defines an entry point, not of the helpers it
  inlines from other files; the digest makes any edit anywhere in the
  package a fresh cache.
* It goes to the first writable of ``$NUMBA_CACHE_DIR``, the package's
  ``__pycache__`` and the user cache directory (``$XDG_CACHE_HOME`` or
  ``~/.cache``). If none is writable the kernels are compiled in memory in
  every process (:data:`CACHE_DIR` is then ``None``): slower to start, same
  results.

``numba.config.CACHE_DIR`` is set only while vicbench's kernels are
decorated and restored afterwards, so other numba users are unaffected.
"""

from __future__ import annotations

import hashlib
import os
import sys
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any, TextIO, TypeVar

import numba
import numpy as np

__all__ = ["CACHE_DIR", "COMPILE_SECONDS", "announce_compile", "cache_candidates", "cached", "first_writable", "kernel"]

F = TypeVar("F", bound=Callable[..., Any])

_PACKAGE = Path(__file__).resolve().parent
_NOT_COMPILED = frozenset({"interpreted.py", "tiers.py"})
"""Modules of the package that numba never compiles (how Python reaches the kernels): not in the digest."""
_LOCK = threading.Lock()


def _digest() -> str:
    h = hashlib.sha256(f"numba {numba.__version__} numpy {np.__version__} {sys.implementation.cache_tag}".encode())
    for path in sorted(_PACKAGE.glob("*.py")):
        if path.name in _NOT_COMPILED:
            continue
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def _writable(path: Path) -> bool:
    try:
        path.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=path).close()
    except OSError:
        return False
    return True


def cache_candidates() -> list[Path]:
    """Where the cache may go, in order: ``$NUMBA_CACHE_DIR``, the package, the user cache directory."""
    name = f"vicbench-kernels-{_digest()}"
    bases = []
    if os.environ.get("NUMBA_CACHE_DIR"):
        bases.append(Path(os.environ["NUMBA_CACHE_DIR"]))
    bases.append(_PACKAGE / "__pycache__")
    bases.append(Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "numba")
    return [base / name for base in bases]


def first_writable(candidates: list[Path]) -> Path | None:
    """The first directory of ``candidates`` that exists or can be made, and takes a file; else None."""
    for path in candidates:
        if _writable(path):
            return path
    return None


CACHE_DIR: Path | None = first_writable(cache_candidates())
"""Where compiled kernels are cached; ``None`` when no candidate is writable (compiled per process)."""


def kernel(fn: F) -> F:
    """Compile ``fn`` in nopython mode (IEEE arithmetic: no fastmath), cached on disk when possible.

    Compilation is lazy (first call); the cache directory is the module's :data:`CACHE_DIR` at decoration.
    """
    if CACHE_DIR is None:
        return numba.njit(cache=False)(fn)  # type: ignore[return-value]
    with _LOCK:
        saved = numba.config.CACHE_DIR
        numba.config.CACHE_DIR = str(CACHE_DIR)
        try:
            return numba.njit(cache=True)(fn)  # type: ignore[return-value]
        except RuntimeError:  # numba found no usable cache locator after all
            return numba.njit(cache=False)(fn)  # type: ignore[return-value]
        finally:
            numba.config.CACHE_DIR = saved


COMPILE_SECONDS = 35
"""What compiling the environment's kernels in the process costs on a 2-core machine, for the message a cold
cache prints: experiments/bench_env.py's ``first_step_cold_foreground_s`` (30-31 s on an idle 2-core AMD EPYC,
docs/performance.md), rounded up."""

_announced = False


def cached(*names: str) -> bool:
    """Whether every kernel ``"module.function"`` (e.g. ``"env_tick.observe"``) has a compiled entry on disk.

    False when the cache is not writable (:data:`CACHE_DIR` is None: every process compiles).
    """
    if CACHE_DIR is None:
        return False
    found = {p.name.split("-", 1)[0] for p in CACHE_DIR.glob("*/*.nbi")}
    return all(name in found for name in names)


def announce_compile(names: tuple[str, ...], stream: TextIO | None = None) -> bool:
    """If a kernel of ``names`` is not cached, say so on ``stream`` (stderr), once per process; True if cold."""
    global _announced
    if cached(*names):
        return False
    if not _announced:
        _announced = True
        where = f"cache: {CACHE_DIR}" if CACHE_DIR is not None else "no writable cache: every process compiles"
        print(
            f"vicbench: compiling kernels, once per install, ~{COMPILE_SECONDS} s ({where})",
            file=stream or sys.stderr,
            flush=True,
        )
    return True
