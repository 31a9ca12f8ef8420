"""Files on disk: atomic writes, deterministic ``.npz``, JSON and safe reading; the one copy of each.

Every file vicbench writes goes through :func:`atomic_write_files` (or its one-file forms
:func:`atomic_write_bytes`, :func:`atomic_write_text`): each target is first written to a
temporary file in the *same directory*, flushed and ``fsync``-ed, and only once every target
has been staged are they moved into place with :func:`os.replace` (atomic on POSIX and
Windows). If anything fails before that point, the temporaries are removed and the targets are
untouched, so a reader never sees a half-written file.

``.npz`` archives are written by :func:`npz_writer` with fixed zip timestamps and a fixed member
order, so the same arrays always give the same bytes (the archive is an ordinary ``.npz``:
:func:`numpy.load` reads it). Reading (:func:`read_npz`) never unpickles. :func:`to_jsonable`
turns tuples, NumPy scalars and non-finite floats into what strict JSON holds;
:func:`json_copy` checks that a mapping is JSON and returns its JSON copy.
"""

from __future__ import annotations

import contextlib
import copy
import json
import math
import os
import tempfile
import zipfile
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from vicbench.errors import ConfigError, DataFormatError

__all__ = [
    "FILE_MODE",
    "Writer",
    "atomic_write_bytes",
    "atomic_write_files",
    "atomic_write_text",
    "bytes_writer",
    "json_copy",
    "json_writer",
    "npz_writer",
    "read_json",
    "read_npz",
    "to_jsonable",
]

FILE_MODE: int = 0o644
"""Permissions of every file vicbench writes (run folders and learning files alike): owner rw, others r."""

#: A function that writes the whole content of one file to a binary stream.
Writer = Callable[[BinaryIO], None]

_ZIP_EPOCH = (1980, 1, 1, 0, 0, 0)


def npz_writer(arrays: Mapping[str, np.ndarray], *, compress: bool = False) -> Writer:
    """Return a :data:`Writer` that stores ``arrays`` as a deterministic ``.npz``.

    Members are written in the mapping's order, named ``<key>.npy``, with a
    fixed timestamp; object arrays are refused (``allow_pickle=False``).
    """
    compression = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED

    def write(stream: BinaryIO) -> None:
        with zipfile.ZipFile(stream, mode="w", compression=compression, allowZip64=True) as archive:
            for name, value in arrays.items():
                info = zipfile.ZipInfo(f"{name}.npy", date_time=_ZIP_EPOCH)
                info.compress_type = compression
                info.external_attr = 0o644 << 16
                with archive.open(info, mode="w", force_zip64=True) as member:
                    np.lib.format.write_array(member, np.asanyarray(value), allow_pickle=False)

    return write


def json_writer(document: Any) -> Writer:
    """Return a :data:`Writer` that stores ``document`` as indented UTF-8 JSON."""
    text = json.dumps(document, indent=2, sort_keys=True, allow_nan=False) + "\n"

    def write(stream: BinaryIO) -> None:
        stream.write(text.encode("utf-8"))

    return write


def atomic_write_files(targets: Sequence[tuple[Path, Writer]]) -> None:
    """Write several files so that none of them is ever seen half-written.

    Each ``(path, writer)`` is staged to a temporary file beside ``path``
    (``fsync``-ed), then all are renamed into place in the given order and the
    directories are ``fsync``-ed. On any error during staging, every
    temporary is deleted, no target is modified, and the error propagates.
    """
    staged: list[tuple[str, Path]] = []
    try:
        for path, write in targets:
            path = Path(path)
            fd, tmp_name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
            staged.append((tmp_name, path))
            with os.fdopen(fd, "wb") as stream:
                write(stream)
                stream.flush()
                os.fsync(stream.fileno())
            os.chmod(tmp_name, FILE_MODE)
        for tmp_name, path in staged:
            os.replace(tmp_name, path)
    except BaseException:
        for tmp_name, _ in staged:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp_name)
        raise
    for directory in {path.parent for _, path in staged}:
        _fsync_directory(directory)


def _fsync_directory(directory: Path) -> None:
    """Flush a directory entry to disk (best effort; not possible on every OS)."""
    with contextlib.suppress(OSError):
        fd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _read_member(archive: zipfile.ZipFile, info: zipfile.ZipInfo, where: str) -> np.ndarray:
    """One ``.npy`` member, its header checked against the member's real size before anything is allocated."""
    fmt = np.lib.format
    with archive.open(info) as fp:
        try:
            version = fmt.read_magic(fp)
            if version == (1, 0):
                shape, fortran, dtype = fmt.read_array_header_1_0(fp)
            elif version in ((2, 0), (3, 0)):
                shape, fortran, dtype = fmt.read_array_header_2_0(fp)
            else:
                raise ValueError(f"unsupported .npy version {version}")
            header_end = fp.tell()
        except Exception as exc:  # numpy raises ValueError, SyntaxError, EOFError... on a damaged header
            raise DataFormatError(f"{where}: damaged .npy header ({type(exc).__name__}: {exc})") from None
        if dtype.hasobject:
            raise DataFormatError(f"{where} cannot be read (Python objects, a pickle: refused, allow_pickle=False)")
        count = 1
        for n in shape:
            count *= int(n)
        expected = count * dtype.itemsize
        actual = info.file_size - header_end
        if expected != actual:
            raise DataFormatError(
                f"{where}: header claims shape {shape} of {dtype} ({expected} bytes) but holds {actual} bytes"
            )
        try:
            data = fp.read(actual)
        except (OSError, EOFError, zipfile.BadZipFile) as exc:
            raise DataFormatError(f"{where}: cannot be read ({exc})") from None
    array = np.frombuffer(data, dtype=dtype, count=count)
    return array.reshape(shape, order="F" if fortran else "C").copy()


def read_npz(path: Path) -> dict[str, np.ndarray]:
    """Load every array of the ``.npz`` file ``path`` without unpickling.

    Each member's header is checked against the member's size before any
    memory is allocated, so a damaged or lying header (claiming 10^12
    elements) is an error, not a ``MemoryError``.

    Raises :class:`DataFormatError` naming the file (and member) when it is
    missing, is not a zip archive of ``.npy`` members, has a damaged header,
    or holds object (pickled) arrays.
    """
    path = Path(path)
    if not path.is_file():
        raise DataFormatError(f"{path}: file not found")
    if not zipfile.is_zipfile(path):
        raise DataFormatError(f"{path}: not a readable .npz archive (not a zip file)")
    out: dict[str, np.ndarray] = {}
    try:
        with zipfile.ZipFile(path) as archive:
            for info in archive.infolist():
                if not info.filename.endswith(".npy"):
                    continue
                name = info.filename[: -len(".npy")]
                out[name] = _read_member(archive, info, f"{path}: field {name!r}")
    except (OSError, EOFError, zipfile.BadZipFile, zipfile.LargeZipFile, NotImplementedError) as exc:
        raise DataFormatError(f"{path}: not a readable .npz archive ({exc})") from exc
    return out


def read_json(path: Path, what: str = "") -> Any:
    """Parse the UTF-8 JSON file ``path``; :class:`DataFormatError` if unreadable (naming ``what`` it should be)."""
    path = Path(path)
    if not path.is_file():
        raise DataFormatError(f"{path}: file not found")
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DataFormatError(f"{path}: not {f'a readable {what}' if what else 'valid UTF-8 JSON'} ({exc})") from exc


def bytes_writer(data: bytes) -> Writer:
    """Return a :data:`Writer` that stores ``data`` as it is."""

    def write(stream: BinaryIO) -> None:
        stream.write(data)

    return write


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (creating its folder if needed)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_files([(path, bytes_writer(data))])


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` (UTF-8) atomically."""
    atomic_write_bytes(path, text.encode("utf-8"))


def to_jsonable(value: Any) -> Any:
    """``value`` with tuples as lists, NumPy scalars as Python numbers and NaN/inf as ``None`` (strict JSON)."""
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, (tuple, list)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, dict):
        return {k: to_jsonable(v) for k, v in value.items()}
    return value


def check_json(where: str, value: Any) -> Any:
    """A deep copy of ``value`` if it is strict JSON (numbers, strings, lists, mappings), else :class:`ConfigError`."""
    try:
        json.dumps(value, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ConfigError(
            f"{where}: values must be JSON-compatible (numbers, strings, lists, mappings): {exc}"
        ) from exc
    return copy.deepcopy(value)


def json_copy(name: str, mapping: Mapping[str, Any]) -> dict[str, Any]:
    """The JSON round trip of ``mapping``; :class:`ConfigError` naming ``name`` if it is not strict JSON."""
    try:
        out: dict[str, Any] = json.loads(json.dumps(dict(mapping), allow_nan=False))
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{name}: must be a JSON-serialisable dict ({exc})") from exc
    return out
