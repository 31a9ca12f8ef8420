"""The model file: one ``.npz`` in the layout common GMM tools read.

Members (no pickles):

``priors``       ``(K,)`` float64, mixing weights, sum 1
``means``        ``(K, D)`` float64, physical units per column
``covariances``  ``(K, D, D)`` float64, SPD
``columns``      ``(D,)`` unicode, exactly ``t, x, y, z, vx, vy, vz, fx, fy, fz``
``metadata``     0-d unicode, a JSON object: ``format``, ``format_version``,
                 ``column_units``, then the model's own metadata (fit report
                 with the BIC curve, config and seeds, alignment, source demo
                 hashes, library versions, ``time_range_s``).

The archive is written atomically and deterministically (fixed zip
timestamps), and the metadata holds no wall-clock data, so fitting the same
demonstrations with the same config and seed yields a byte-identical file.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Final

import numpy as np

from vicbench.errors import ConfigError, DataFormatError
from vicbench.io_atomic import atomic_write_files, npz_writer, read_npz
from vicbench.learning.columns import COLUMN_UNITS, COLUMNS
from vicbench.learning.gmm_model import GMMModel

MODEL_FORMAT_NAME: Final[str] = "vicbench.gmm"
MODEL_FORMAT_VERSION: Final[int] = 1
MODEL_FIELDS: Final[tuple[str, ...]] = ("priors", "means", "covariances", "columns", "metadata")
_FORMAT_KEYS: Final[tuple[str, ...]] = ("format", "format_version", "column_units")
MODEL_MAX_BYTES: Final[int] = 16 * 1024 * 1024
"""Largest declared uncompressed size of a model file's arrays (16 MiB: 20 000 components of 10 columns)."""


def save_model(model: GMMModel, path: str | Path) -> Path:
    """Write ``model`` to ``path`` (must end in ``.npz``) atomically; return the path.

    Missing parent directories are created.
    """
    path = Path(path)
    if path.suffix != ".npz":
        raise ConfigError(f"path: a model file must end in '.npz', got {str(path)!r}")
    header = {"format": MODEL_FORMAT_NAME, "format_version": MODEL_FORMAT_VERSION, "column_units": COLUMN_UNITS}
    metadata = {**{k: v for k, v in model.metadata.items() if k not in _FORMAT_KEYS}, **header}
    arrays = {
        "priors": model.priors,
        "means": model.means,
        "covariances": model.covariances,
        "columns": np.array(model.columns, dtype=np.str_),
        "metadata": np.array(json.dumps(metadata, sort_keys=True, allow_nan=False), dtype=np.str_),
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_files([(path, npz_writer(arrays))])
    return path


def load_model(path: str | Path) -> GMMModel:
    """Read and validate a model file written by :func:`save_model`.

    Rejects with :class:`DataFormatError` naming the file and field: a missing
    or unexpected member, non-float arrays, columns other than ``COLUMNS``,
    unreadable metadata or an unknown format name/version, arrays declaring more than
    :data:`MODEL_MAX_BYTES` (checked before anything is read), and every check of
    :func:`~vicbench.learning.gmm_model.validate_gmm_arrays` (shapes, finite,
    priors summing to 1, symmetric positive definite covariances).
    """
    path = Path(path)
    arrays = read_npz(path, max_bytes=MODEL_MAX_BYTES, max_members=len(MODEL_FIELDS))
    for name in MODEL_FIELDS:
        if name not in arrays:
            raise DataFormatError(f"{path}: missing field {name!r} (expected fields {list(MODEL_FIELDS)})")
    extra = sorted(set(arrays) - set(MODEL_FIELDS))
    if extra:
        raise DataFormatError(f"{path}: unexpected field(s) {extra} (expected fields {list(MODEL_FIELDS)})")
    columns = arrays["columns"]
    if columns.dtype.kind != "U" or columns.ndim != 1 or tuple(columns.tolist()) != COLUMNS:
        raise DataFormatError(f"{path}: field 'columns' must be exactly {list(COLUMNS)}, got {columns.tolist()!r}")
    metadata = _read_metadata(path, arrays["metadata"])
    for name in ("priors", "means", "covariances"):
        if arrays[name].dtype.kind != "f":
            raise DataFormatError(f"{path}: field {name!r} must be a float array, got dtype {arrays[name].dtype}")
    try:
        return GMMModel(
            priors=arrays["priors"],
            means=arrays["means"],
            covariances=arrays["covariances"],
            columns=COLUMNS,
            metadata={k: v for k, v in metadata.items() if k not in _FORMAT_KEYS},
        )
    except ConfigError as exc:
        raise DataFormatError(f"{path}: field {exc}") from exc


def _read_metadata(path: Path, raw: np.ndarray) -> dict[str, object]:
    """Parse and check the metadata member (format name and version, units)."""
    if raw.dtype.kind != "U" or raw.ndim != 0:
        raise DataFormatError(f"{path}: field 'metadata' must be a 0-d unicode array holding JSON")
    try:
        metadata = json.loads(str(raw))
    except json.JSONDecodeError as exc:
        raise DataFormatError(f"{path}: field 'metadata' is not valid JSON ({exc})") from exc
    if not isinstance(metadata, dict):
        raise DataFormatError(f"{path}: field 'metadata' must be a JSON object")
    if metadata.get("format") != MODEL_FORMAT_NAME:
        raise DataFormatError(
            f"{path}: field 'metadata.format' is {metadata.get('format')!r}, expected {MODEL_FORMAT_NAME!r}"
        )
    version = metadata.get("format_version")
    if isinstance(version, bool) or version != MODEL_FORMAT_VERSION:
        raise DataFormatError(
            f"{path}: field 'metadata.format_version' is {version!r}; "
            f"this vicbench reads version {MODEL_FORMAT_VERSION}"
        )
    if metadata.get("column_units") != COLUMN_UNITS:
        raise DataFormatError(f"{path}: field 'metadata.column_units' must be {COLUMN_UNITS}")
    return metadata
