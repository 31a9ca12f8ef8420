"""Compile the environment's kernels into the on-disk cache: what ``vicbench run`` does up front, and what the
background compile of :mod:`vicbench.kernels.tiers` runs (``python -m vicbench.benchmark.warmup --background``).

A tick of an undisturbed episode (the compiled loop), a disturbed one (the per-tick path) and one decision of
the OS policy (its exact QP) call every kernel an episode of the benchmark calls, with the argument types it
calls them with. When all of it ran, :data:`vicbench.kernels.tiers.DONE_FILE` is written into the cache
(atomically), which tells other processes that the cache is complete.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import time
from collections.abc import Iterator, Sequence
from pathlib import Path

from vicbench.io_atomic import atomic_write_text
from vicbench.kernels import jit, tiers

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None  # type: ignore[assignment]

__all__ = ["compile_env_kernels", "main", "warm"]


def compile_env_kernels() -> float:
    """Run the ticks that compile every kernel of an episode (or load them from the cache), compiled in this
    process whatever its tier; its seconds. When the cache then holds every kernel of ``ENV_KERNELS``, write
    :data:`~vicbench.kernels.tiers.DONE_FILE`."""
    import gymnasium as gym

    from vicbench import ENV_IDS
    from vicbench.envs.disturbances import HumanStop
    from vicbench.policies import make_policy

    t0 = time.perf_counter()
    tiers.use_compiled()  # an interpreted process (a background compile running) compiles here all the same
    # An undisturbed tick (the compiled loop) and a disturbed one (the per-tick path) compile every kernel.
    for disturbances in ([], [HumanStop(at=0.0, duration=0.01)]):
        with tiers.foreground():  # compiled here, whatever VICBENCH_COMPILE says
            env = gym.make(ENV_IDS["nominal"], max_episode_seconds=0.002, disturbances=disturbances)
        obs, _ = env.reset(seed=0)
        if disturbances:
            env.step(env.action_space.low)
        else:  # the OS policy's exact QP too
            policy = make_policy("OS", env)
            policy.reset(0)
            env.step(policy.act(obs))
        env.close()
    if jit.CACHE_DIR is not None and jit.cached(*tiers.ENV_KERNELS):
        atomic_write_text(jit.CACHE_DIR / tiers.DONE_FILE, f"compiled by pid {os.getpid()}\n")
    return time.perf_counter() - t0


@contextlib.contextmanager
def _exclusive(path: Path) -> Iterator[None]:
    """Hold ``path``'s ``flock`` (waiting for another holder), so that one process compiles at a time."""
    if fcntl is None:  # pragma: no cover - not POSIX: no lock (two processes may compile the same kernels)
        yield
        return
    fd = os.open(path, os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0), 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


def warm() -> float | None:
    """Compile the kernels into the cache, one process at a time (``warm.lock``); None when there is no
    writable cache or another process completed it meanwhile, else the seconds it took."""
    cache = jit.CACHE_DIR
    if cache is None:
        return None
    with _exclusive(cache / tiers.LOCK_FILE):
        if (cache / tiers.DONE_FILE).is_file():
            return None
        return compile_env_kernels()


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m vicbench.benchmark.warmup", description=__doc__)
    parser.add_argument("--background", action="store_true", help="as the background compile: quiet")
    args = parser.parse_args(argv)
    if jit.CACHE_DIR is None:
        print("vicbench: no writable kernel cache; nothing to warm (every process compiles)", file=sys.stderr)
        return 0
    seconds = warm()
    if not args.background and seconds is not None:
        print(f"vicbench: kernels compiled in {seconds:.0f} s (cache: {jit.CACHE_DIR})", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
