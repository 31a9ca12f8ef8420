"""Model files: exact round trip, the common npz layout, every malformed case rejected by name, atomic writes."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from helpers import npy_bytes, replace_zip_member

from vicbench.envs.reference import default_reference_path
from vicbench.errors import ConfigError, DataFormatError
from vicbench.learning import GMMModel, load_model, save_model
from vicbench.learning.columns import COLUMN_UNITS, COLUMNS

K, D = 3, len(COLUMNS)


def make_model() -> GMMModel:
    rng = np.random.default_rng(0)
    a = rng.normal(size=(K, D, D))
    covs = a @ np.swapaxes(a, 1, 2) + 0.1 * np.eye(D)
    return GMMModel(
        priors=np.array([0.2, 0.3, 0.5]),
        means=rng.normal(size=(K, D)),
        covariances=covs,
        metadata={"fit": {"ks": [2, 3], "bic": [10.5, 9.25], "chosen_k": 3}, "time_range_s": [0.0, 12.5]},
    )


@pytest.fixture
def saved(tmp_path: Path) -> tuple[Path, dict[str, np.ndarray]]:
    path = save_model(make_model(), tmp_path / "model.npz")
    with np.load(path) as raw:
        return path, {name: raw[name] for name in raw.files}


def test_round_trip_is_exact(tmp_path: Path) -> None:
    model = make_model()
    path = save_model(model, tmp_path / "nested" / "model.npz")
    loaded = load_model(path)
    for name in ("priors", "means", "covariances"):
        assert getattr(loaded, name).tobytes() == getattr(model, name).tobytes(), name
    assert loaded.columns == COLUMNS
    assert loaded.metadata == model.metadata
    assert loaded.time_range == (0.0, 12.5)
    # Re-saving a loaded model reproduces the file byte for byte.
    again = save_model(loaded, tmp_path / "again.npz")
    assert again.read_bytes() == path.read_bytes()


def test_layout_is_plain_npz_readable_without_vicbench(saved: tuple[Path, dict[str, np.ndarray]]) -> None:
    _, raw = saved
    assert sorted(raw) == ["columns", "covariances", "means", "metadata", "priors"]
    assert raw["priors"].shape == (K,) and raw["means"].shape == (K, D) and raw["covariances"].shape == (K, D, D)
    assert raw["columns"].tolist() == ["t", "x", "y", "z", "vx", "vy", "vz", "fx", "fy", "fz"]
    meta = json.loads(str(raw["metadata"]))
    assert meta["format"] == "vicbench.gmm" and meta["format_version"] == 1
    assert meta["column_units"] == COLUMN_UNITS and meta["fit"]["bic"] == [10.5, 9.25]


def _not_spd(c: np.ndarray) -> np.ndarray:
    c = c.copy()
    c[1] = np.diag(np.r_[1.0, -1.0, np.ones(D - 2)])
    return c


def _asymmetric(c: np.ndarray) -> np.ndarray:
    c = c.copy()
    c[0, 0, 1] += 1e-3
    return c


def _nan(a: np.ndarray) -> np.ndarray:
    a = a.copy()
    a[0, 0] = np.nan
    return a


def _metadata(**changes: Any):
    def edit(raw: np.ndarray) -> np.ndarray:
        meta = json.loads(str(raw))
        for key, value in changes.items():
            if value is None:
                meta.pop(key)
            else:
                meta[key] = value
        return np.array(json.dumps(meta))

    return edit


MALFORMED = [
    ("missing priors", "priors", None, r"missing field 'priors'"),
    ("missing metadata", "metadata", None, r"missing field 'metadata'"),
    ("columns swapped", "columns", lambda c: c[[0, 2, 1, *range(3, D)]], r"field 'columns' must be exactly \['t', 'x'"),
    ("columns renamed", "columns", lambda c: np.array(["time", *c[1:]]), r"field 'columns' must be exactly"),
    ("columns as bytes", "columns", lambda c: c.astype("S2"), r"field 'columns' must be exactly"),
    ("too few columns", "columns", lambda c: c[:-1], r"field 'columns' must be exactly"),
    ("not SPD", "covariances", _not_spd, r"field covariances: component 1 is not positive definite"),
    ("asymmetric", "covariances", _asymmetric, r"field covariances: component 0 is not symmetric"),
    ("covariance shape", "covariances", lambda c: c[:, :-1, :-1], r"covariances: expected shape \(3, 10, 10\)"),
    ("means shape", "means", lambda m: m[:2], r"means: expected shape \(3, 10\)"),
    ("NaN mean", "means", _nan, r"field means: values must be finite"),
    ("priors sum", "priors", lambda p: p * 1.1, r"field priors: must sum to 1"),
    ("negative prior", "priors", lambda p: np.array([-0.1, 0.6, 0.5]), r"field priors: must be >= 0"),
    ("integer priors", "priors", lambda p: np.array([0, 0, 1]), r"field 'priors' must be a float array"),
    ("bad version", "metadata", _metadata(format_version=2), r"'metadata.format_version' is 2; .* reads version 1"),
    ("no version", "metadata", _metadata(format_version=None), r"'metadata.format_version' is None"),
    ("bad format", "metadata", _metadata(format="sklearn"), r"'metadata.format' is 'sklearn'"),
    ("bad units", "metadata", _metadata(column_units={"t": "ms"}), r"'metadata.column_units' must be"),
    ("metadata not json", "metadata", lambda m: np.array("{oops"), r"field 'metadata' is not valid JSON"),
    ("metadata not object", "metadata", lambda m: np.array("[1, 2]"), r"field 'metadata' must be a JSON object"),
    ("metadata wrong type", "metadata", lambda m: np.zeros(3), r"field 'metadata' must be a 0-d unicode array"),
]


@pytest.mark.parametrize(("case", "field", "edit", "message"), MALFORMED, ids=[m[0] for m in MALFORMED])
def test_malformed_model_is_rejected_naming_file_and_field(
    saved: tuple[Path, dict[str, np.ndarray]], case: str, field: str, edit, message: str
) -> None:
    path, raw = saved
    if edit is None:
        del raw[field]
    else:
        raw[field] = edit(raw[field])
    np.savez(path, **raw)
    with pytest.raises(DataFormatError, match=message) as info:
        load_model(path)
    assert str(path) in str(info.value)


def test_unexpected_member_and_pickles_and_non_archives(saved: tuple[Path, dict[str, np.ndarray]]) -> None:
    path, raw = saved
    np.savez(path, **raw, extra=np.zeros(2))
    with pytest.raises(DataFormatError, match=r"6 arrays, more than the 5 allowed"):
        load_model(path)
    np.savez(path, **{**raw, "means": np.array([object()], dtype=object)})
    with pytest.raises(DataFormatError, match=r"field 'means' cannot be read"):
        load_model(path)
    np.save(path.with_suffix(".npy"), raw["means"])
    path.with_suffix(".npy").replace(path)
    with pytest.raises(DataFormatError, match=r"model.npz: not a readable .npz archive"):
        load_model(path)
    with pytest.raises(DataFormatError, match=r"absent.npz: file not found"):
        load_model(path.parent / "absent.npz")


class Boom(RuntimeError):
    pass


@pytest.mark.parametrize("existing", [False, True])
def test_failed_write_leaves_no_partial_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, existing: bool) -> None:
    path = tmp_path / "model.npz"
    if existing:
        save_model(make_model(), path)
        before = path.read_bytes()
    real = np.lib.format.write_array
    calls = {"n": 0}

    def failing(*args: Any, **kwargs: Any) -> None:
        calls["n"] += 1
        if calls["n"] == 3:  # priors and means already in the temporary archive
            raise Boom("disk full")
        real(*args, **kwargs)

    monkeypatch.setattr(np.lib.format, "write_array", failing)
    with pytest.raises(Boom):
        save_model(make_model(), path)
    assert [p.name for p in tmp_path.iterdir()] == (["model.npz"] if existing else [])
    if existing:
        assert path.read_bytes() == before
        monkeypatch.undo()
        load_model(path)


def test_model_constructor_validates_naming_the_field() -> None:
    good = make_model()
    with pytest.raises(ConfigError, match=r"columns: expected exactly \['t', 'x'"):
        GMMModel(good.priors, good.means, good.covariances, columns=("x", *COLUMNS[1:]))
    with pytest.raises(ConfigError, match=r"priors: expected shape \(K,\) with K >= 1"):
        GMMModel(np.zeros(0), good.means[:0], good.covariances[:0])
    with pytest.raises(ConfigError, match="metadata: must be a JSON-serialisable dict"):
        GMMModel(good.priors, good.means, good.covariances, metadata={"a": np.zeros(2)})
    with pytest.raises(ConfigError, match=r"path: a model file must end in '.npz'"):
        save_model(good, "model.pkl")


def test_model_arrays_are_read_only_copies() -> None:
    priors = np.array([0.5, 0.5])
    means = np.zeros((2, D))
    covs = np.stack([np.eye(D)] * 2)
    model = GMMModel(priors, means, covs)
    priors[0] = 0.9
    assert model.priors[0] == 0.5
    with pytest.raises(ValueError, match="read-only"):
        model.means[0, 0] = 1.0
    assert model.time_range == (0.0, 0.0)  # no metadata: span of the component time means


def test_a_model_whose_header_claims_1e12_elements_is_an_error_not_a_memory_error(tmp_path: Path) -> None:
    path = tmp_path / "model.npz"
    path.write_bytes(default_reference_path().read_bytes())
    header = "{'descr': '<f8', 'fortran_order': False, 'shape': (10**12,), }"
    replace_zip_member(path, "means.npy", npy_bytes(header, b""))
    with pytest.raises(DataFormatError, match=r"model.npz: field 'means'"):
        load_model(path)
    replace_zip_member(
        path, "means.npy", npy_bytes("{'descr': '<f8', 'fortran_order': False, 'shape': (1000000000000,), }", b"")
    )
    with pytest.raises(DataFormatError, match=r"header claims shape \(1000000000000,\)"):
        load_model(path)
