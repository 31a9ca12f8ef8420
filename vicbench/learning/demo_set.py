"""A directory of demonstrations: ``demo_000.npz`` + ``demo_000.json``, ...

Layout expected by ``vicbench learn DEMOS_DIR``::

    DEMOS_DIR/
        demo_000.npz   demo_000.json
        demo_001.npz   demo_001.json
        ...

Files are numbered from 0 without gaps; other files in the directory are
ignored. Demonstrations are returned in numeric order.
"""

from __future__ import annotations

import os
import re
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Final

from vicbench.errors import ConfigError, DataFormatError
from vicbench.learning.demonstration import Demonstration, load_demo, save_demo, sidecar_path

#: File name pattern of the i-th demonstration.
DEMO_FILE_PATTERN: Final[str] = "demo_{index:03d}.npz"
_DEMO_RE: Final[re.Pattern[str]] = re.compile(r"^demo_(\d{3,})\.npz$")


def demo_paths(directory: str | Path) -> list[Path]:
    """Sorted ``demo_XXX.npz`` paths in ``directory``.

    Raises :class:`DataFormatError` if the directory does not exist, holds no
    demonstration, or the numbering has a gap or a duplicate.
    """
    directory = Path(directory)
    if not directory.is_dir():
        raise DataFormatError(f"{directory}: demonstration directory not found")
    found: dict[int, Path] = {}
    for path in directory.iterdir():
        match = _DEMO_RE.match(path.name)
        if match:
            index = int(match.group(1))
            if index in found:
                raise DataFormatError(
                    f"{directory}: two files claim demonstration {index}: {found[index].name}, {path.name}"
                )
            found[index] = path
    if not found:
        first = DEMO_FILE_PATTERN.format(index=0)
        raise DataFormatError(f"{directory}: no demonstration files (expected {first}, ...)")
    indices = sorted(found)
    if indices != list(range(len(indices))):
        missing = sorted(set(range(indices[-1] + 1)) - set(indices))
        raise DataFormatError(f"{directory}: demonstration numbering has gaps, missing index(es) {missing}")
    return [found[i] for i in indices]


def load_demo_set(directory: str | Path) -> tuple[Demonstration, ...]:
    """Load and validate every demonstration of ``directory`` (see :func:`demo_paths`)."""
    return tuple(load_demo(path) for path in demo_paths(directory))


def check_demo_target(directory: str | Path, *, overwrite: bool = False) -> list[Path]:
    """The demonstration files already in ``directory``; :class:`ConfigError` if it cannot receive a set.

    Refused: ``directory`` names an existing file, or holds demonstrations and ``overwrite`` is false.
    Cheap, so callers check before recording anything.
    """
    directory = Path(directory)
    if directory.exists() and not directory.is_dir():
        raise ConfigError(f"directory: {str(directory)!r} is an existing file, not a folder for demonstrations")
    if not directory.is_dir():
        ancestor = directory.parent
        while not ancestor.exists() and ancestor != ancestor.parent:
            ancestor = ancestor.parent
        if not ancestor.is_dir():
            raise ConfigError(f"directory: {str(directory)!r} cannot be created: {str(ancestor)!r} is a file")
        _check_writable(ancestor, directory)
        return []
    existing = sorted(p for p in directory.iterdir() if _DEMO_RE.match(p.name))
    if existing and not overwrite:
        raise ConfigError(
            f"directory: {directory} already holds {len(existing)} demonstration file(s); "
            "pass overwrite=True (--overwrite) to replace them"
        )
    _check_writable(directory, directory)
    return existing


def _check_writable(folder: Path, directory: Path) -> None:
    """Create and remove a probe file in ``folder``: a read-only folder or file system is refused up front."""
    try:
        fd, name = tempfile.mkstemp(dir=folder, prefix=".vicbench-probe-")
    except OSError as exc:
        raise ConfigError(f"directory: cannot write {str(directory)!r} ({exc.strerror or exc})") from None
    os.close(fd)
    os.unlink(name)


def save_demo_set(directory: str | Path, demos: Sequence[Demonstration], *, overwrite: bool = False) -> list[Path]:
    """Write ``demos`` as ``demo_000.npz``... (each pair atomically) into ``directory``.

    The directory is created if needed. If it already holds demonstration
    files, :class:`ConfigError` is raised unless ``overwrite`` is true; then
    any stale ``demo_XXX`` pair beyond ``len(demos)`` is removed after the new
    files are written. Returns the written ``.npz`` paths.
    """
    directory = Path(directory)
    if len(demos) == 0:
        raise ConfigError("demos: expected at least one demonstration, got 0")
    existing = check_demo_target(directory, overwrite=overwrite)
    try:
        directory.mkdir(parents=True, exist_ok=True)
        written = [save_demo(demo, directory / DEMO_FILE_PATTERN.format(index=i)) for i, demo in enumerate(demos)]
    except OSError as exc:  # a full disk, a file system turned read-only: each written pair is complete
        raise ConfigError(f"directory: cannot write the demonstrations into {str(directory)!r} ({exc})") from exc
    keep = set(written)
    for stale in existing:
        if stale not in keep:
            stale.unlink(missing_ok=True)
            sidecar_path(stale).unlink(missing_ok=True)
    return written
