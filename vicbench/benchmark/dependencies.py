"""What an episode depends on besides its own settings: the files it names and the package version.

An env kwarg such as ``params=p.yaml`` or ``reference=MODEL.npz`` names a
file; the episode's outcome depends on that file's *content*, not on its
name. :func:`dependency_digests` finds every string in the task's settings
that names an existing file (env kwargs, policy params, a ``file.py:Class``
policy path) and hashes its bytes, plus the shipped default reference model.
The episode fingerprint and the run folder's identity both include these
digests and the vicbench version, so editing a file a run used makes its
episodes stale.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.resources
import importlib.util
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

__all__ = ["DEFAULT_REFERENCE_KEY", "dependency_digests", "file_digest"]

DEFAULT_REFERENCE_KEY: str = "<vicbench default reference>"
"""Key of the shipped default reference model in :func:`dependency_digests`."""

_MAX_NAME = 4096


def _strings(value: Any) -> Iterator[str]:
    if isinstance(value, str):
        yield value
    elif isinstance(value, Mapping):
        for v in value.values():
            yield from _strings(v)
    elif isinstance(value, (list, tuple)):
        for v in value:
            yield from _strings(v)


@functools.lru_cache(maxsize=256)
def _digest(path: str, stamp: tuple[int, int, int]) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def file_digest(path: str | Path) -> str:
    """SHA-256 of the file's bytes (cached per (inode, mtime, size))."""
    st = Path(path).stat()
    return _digest(str(Path(path).resolve()), (st.st_ino, st.st_mtime_ns, st.st_size))


def _as_file(text: str) -> Path | None:
    if not text or len(text) > _MAX_NAME or "\n" in text or "\0" in text:
        return None
    try:
        p = Path(text).expanduser()
        return p if p.is_file() else None
    except (OSError, ValueError):
        return None


def _module_source(module: str) -> Path | None:
    """The source file of the importable module ``module`` (``None``: not found, built in, or not a file)."""
    if not module or len(module) > _MAX_NAME or not all(part.isidentifier() for part in module.split(".")):
        return None
    try:
        spec = importlib.util.find_spec(module)
    except (ImportError, ValueError, AttributeError):
        return None
    origin = getattr(spec, "origin", None)
    if not origin or not getattr(spec, "has_location", False):
        return None
    path = Path(origin)
    return path if path.is_file() else None


def _default_reference() -> Path:
    return Path(str(importlib.resources.files("vicbench") / "data" / "reference_default.npz"))


def dependency_digests(*settings: Any, policy_name: str = "") -> dict[str, str]:
    """``{file name as written: sha256}`` for every existing file named in ``settings``.

    ``policy_name`` of the form ``path/to/file.py:Class`` adds that file, ``pkg.mod:Class`` the source
    file of the module ``pkg.mod`` (key ``<module pkg.mod>``), so editing a plug-in makes its episodes
    stale either way. The
    shipped default reference model is always included (key
    :data:`DEFAULT_REFERENCE_KEY`).
    """
    out: dict[str, str] = {}
    names = [s for value in settings for s in _strings(value)]
    module, sep, _attr = policy_name.rpartition(":")
    if sep and module:
        names.append(module)
        if _as_file(module) is None:  # an import path pkg.mod:Class: the module's source file
            source = _module_source(module)
            if source is not None:
                out[f"<module {module}>"] = file_digest(source)
    for name in names:
        path = _as_file(name)
        if path is not None:
            out[name] = file_digest(path)
    default = _default_reference()
    if default.is_file():
        out[DEFAULT_REFERENCE_KEY] = file_digest(default)
    return dict(sorted(out.items()))
