"""One process at a time in a folder: an OS advisory lock on ``FOLDER/.vicbench.lock``.

:func:`lock_folder` is what ``vicbench run``, ``report`` and ``train`` hold while
they own a folder. The lock is ``flock`` on the lock file, released by the OS
when the process ends, however it ends (no stale lock to clean up).

The lock file is never a way to write elsewhere: it is opened with
``O_NOFOLLOW`` (a symbolic link in its place is refused, its target untouched),
must be a regular file with a single link (a hard link to another file is
refused), and is never truncated: the owner's pid is written over the first
:data:`PID_WIDTH` bytes only, which is all a lock file of ours ever holds.
"""

from __future__ import annotations

import contextlib
import os
import stat
from collections.abc import Iterator
from pathlib import Path

from vicbench.errors import ConfigError

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None  # type: ignore[assignment]

__all__ = ["LOCK_FILE", "PID_WIDTH", "lock_folder"]

LOCK_FILE: str = ".vicbench.lock"
PID_WIDTH: int = 21
"""Bytes of the pid record (right-aligned digits and a newline), always written at offset 0."""

_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)


def _owner(fd: int) -> str:
    with contextlib.suppress(OSError, ValueError):
        return f" (pid {int(os.pread(fd, PID_WIDTH, 0).decode().strip() or 0)})"
    return ""


@contextlib.contextmanager
def lock_folder(folder: str | Path, what: str = "--out", user: str = "vicbench run") -> Iterator[None]:
    """Hold ``FOLDER/.vicbench.lock`` (exclusive, non-blocking) for the body.

    ``what`` names the folder's option in messages; ``user`` says what holds such locks.
    Raises :class:`ConfigError` when the folder cannot be created, the lock file is a
    link or not a regular file, or another process holds the lock.
    """
    folder = Path(folder)
    path = folder / LOCK_FILE
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd = os.open(path, os.O_RDWR | os.O_CREAT | _NOFOLLOW, 0o644)
    except OSError as exc:
        if path.is_symlink():
            raise ConfigError(
                f"{what}: {str(path)!r} is a symbolic link, not a vicbench lock file; nothing was written "
                "(remove the link)"
            ) from None
        raise ConfigError(f"{what}: cannot create or lock {str(folder)!r} ({exc.strerror or exc})") from exc
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode) or info.st_nlink != 1:
            raise ConfigError(
                f"{what}: {str(path)!r} is not a vicbench lock file (a {'hard-linked ' if info.st_nlink != 1 else ''}"
                f"{'file' if stat.S_ISREG(info.st_mode) else 'special file'}); nothing was written (remove it)"
            )
        if fcntl is not None:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                raise ConfigError(
                    f"{what}: {str(folder)!r} is in use by another {user}{_owner(fd)}; wait for it to end "
                    "or use another folder"
                ) from None
        with contextlib.suppress(OSError):  # the pid is informative only (a full disk must not stop the run)
            os.pwrite(fd, f"{os.getpid():>{PID_WIDTH - 1}}\n".encode(), 0)
        yield
    finally:
        os.close(fd)  # releases the lock
