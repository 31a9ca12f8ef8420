"""Demonstration files: exact round trip, every malformed case rejected by name, atomic writes."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from helpers import make_demo, npy_bytes, replace_zip_member

from vicbench.errors import ConfigError, DataFormatError
from vicbench.io_atomic import Writer
from vicbench.learning import Demonstration, load_demo, load_demo_set, save_demo, save_demo_set
from vicbench.learning.demo_set import demo_paths
from vicbench.learning.demonstration import DEMO_FIELDS, sidecar_path


def arrays_of(demo: Demonstration) -> dict[str, np.ndarray]:
    return {spec.name: np.array(getattr(demo, spec.name)) for spec in DEMO_FIELDS}


def write_raw(path: Path, arrays: dict[str, np.ndarray], sidecar: dict[str, Any]) -> None:
    np.savez(path, **arrays)
    sidecar_path(path).write_text(json.dumps(sidecar))


@pytest.fixture
def saved(tmp_path: Path) -> tuple[Path, dict[str, np.ndarray], dict[str, Any]]:
    path = save_demo(make_demo(), tmp_path / "demo_000.npz")
    return path, arrays_of(make_demo()), json.loads(sidecar_path(path).read_text())


def test_round_trip_is_exact(tmp_path: Path) -> None:
    demo = make_demo()
    path = demo.save(tmp_path / "sub" / "demo_000.npz")
    loaded = Demonstration.load(path)
    for spec in DEMO_FIELDS:
        a, b = getattr(demo, spec.name), getattr(loaded, spec.name)
        assert a.dtype == b.dtype == np.dtype(spec.dtype)
        assert a.tobytes() == b.tobytes(), spec.name
    assert loaded.metadata == demo.metadata
    assert loaded.content_hash() == demo.content_hash()
    side = json.loads(sidecar_path(path).read_text())
    assert side["format"] == "vicbench.demonstration" and side["format_version"] == 1
    assert side["fields"]["x_d"] == {"unit": "m", "dtype": "float64", "shape": [500, 3]}
    assert side["fields"]["xd_d"]["unit"] == "m/s" and side["fields"]["f_ext_hat"]["unit"] == "N"
    assert side["fields"]["t"]["unit"] == "s"
    # The archive is an ordinary npz other tools can read.
    with np.load(path) as raw:
        assert sorted(raw.files) == sorted(spec.name for spec in DEMO_FIELDS)


def test_saving_twice_gives_identical_bytes(tmp_path: Path) -> None:
    a = save_demo(make_demo(), tmp_path / "a.npz")
    b = save_demo(make_demo(), tmp_path / "b.npz")
    assert a.read_bytes() == b.read_bytes()
    assert sidecar_path(a).read_bytes() == sidecar_path(b).read_bytes()


def _drop(name: str):
    def edit(arrays: dict[str, np.ndarray], side: dict[str, Any]) -> None:
        del arrays[name]

    return edit


def _set_array(name: str, fn):
    def edit(arrays: dict[str, np.ndarray], side: dict[str, Any]) -> None:
        arrays[name] = fn(arrays[name])

    return edit


def _set_side(fn):
    def edit(arrays: dict[str, np.ndarray], side: dict[str, Any]) -> None:
        fn(side)

    return edit


def _nan_at(a: np.ndarray) -> np.ndarray:
    a = a.copy()
    a[10, 2] = np.nan
    return a


def _swap_t(t: np.ndarray) -> np.ndarray:
    t = t.copy()
    t[100], t[101] = t[101], t[100]
    return t


def _gap(t: np.ndarray) -> np.ndarray:
    t = t.copy()
    t[300:] += 0.005
    return t


MALFORMED = [
    ("missing field", _drop("xd_d"), r"missing field 'xd_d'"),
    ("missing enum field", _drop("mode"), r"missing field 'mode'"),
    ("unexpected field", lambda arrays, side: arrays.update(extra=np.zeros(3)), r"unexpected field\(s\) \['extra'\]"),
    ("wrong shape", _set_array("x_d", lambda a: a[:, :2].copy()), r"x_d: expected shape \(500, 3\)"),
    ("inconsistent N", _set_array("f_contact", lambda a: a[:-1].copy()), r"f_contact: expected shape \(500, 3\)"),
    ("wrong dtype", _set_array("x_d", lambda a: a.astype(np.float32)), r"field 'x_d' has dtype float32"),
    ("wrong enum dtype", _set_array("mode", lambda a: a.astype(np.int64)), r"field 'mode' has dtype int64"),
    ("NaN", _set_array("f_ext_hat", _nan_at), r"f_ext_hat: 1 non-finite value\(s\), first at sample 10"),
    ("non-monotonic t", _set_array("t", _swap_t), r"t: must be strictly increasing; t\[101\]"),
    ("gap in t", _set_array("t", _gap), r"t: step t\[300\] - t\[299\] = 0.006 s is not a 0.001 s"),
    ("500 Hz", _set_array("t", lambda t: t[0] + 2 * (t - t[0])), r"t: step .* is not a 0.001 s \(1 kHz\)"),
    ("slow clock", _set_array("t", lambda t: t[0] + 1.04 * (t - t[0])), r"t: mean sample rate 961.538 Hz"),
    ("enum out of range", _set_array("admittance_level", lambda a: a + 1), r"admittance_level: values \[3\]"),
    ("bad version", _set_side(lambda s: s.update(format_version=2)), r"'format_version' is 2; .* reads version 1"),
    ("bad format", _set_side(lambda s: s.update(format="other")), r"field 'format' is 'other'"),
    ("no version", _set_side(lambda s: s.pop("format_version")), r"missing field 'format_version'"),
    ("bad unit", _set_side(lambda s: s["fields"]["xd_d"].update(unit="mm/s")), r"'xd_d' has unit 'mm/s'"),
    ("bad sidecar dtype", _set_side(lambda s: s["fields"]["t"].update(dtype="float32")), r"'t' has dtype 'float32'"),
    ("no unit entry", _set_side(lambda s: s["fields"].pop("f_contact")), r"'f_contact' is not described"),
    ("bad rate", _set_side(lambda s: s.update(sample_rate_hz=500.0)), r"'sample_rate_hz' is 500.0"),
    ("bad declared shape", _set_side(lambda s: s["fields"]["x_d"].update(shape=[400, 3])), r"'x_d' shape \[400, 3\]"),
    ("hash mismatch", _set_side(lambda s: s.update(content_sha256="0" * 64)), r"'content_sha256' does not match"),
]


@pytest.mark.parametrize(("case", "edit", "message"), MALFORMED, ids=[m[0] for m in MALFORMED])
def test_malformed_file_is_rejected_naming_file_and_field(
    saved: tuple[Path, dict[str, np.ndarray], dict[str, Any]], case: str, edit, message: str
) -> None:
    path, arrays, side = saved
    edit(arrays, side)
    write_raw(path, arrays, side)
    with pytest.raises(DataFormatError, match=message) as info:
        load_demo(path)
    assert path.stem in str(info.value)  # names the file (.npz or its .json sidecar)


def test_missing_and_corrupt_files(tmp_path: Path) -> None:
    path = save_demo(make_demo(), tmp_path / "demo_000.npz")
    sidecar_path(path).unlink()
    with pytest.raises(DataFormatError, match=r"demo_000.json: file not found"):
        load_demo(path)
    sidecar_path(path).write_text("{")
    with pytest.raises(DataFormatError, match=r"demo_000.json: not valid UTF-8 JSON"):
        load_demo(path)
    path.write_bytes(b"not a zip")
    with pytest.raises(DataFormatError, match=r"demo_000.npz: not a readable .npz archive \(not a zip file\)"):
        load_demo(path)
    with pytest.raises(DataFormatError, match=r"nothing.npz"):
        load_demo(tmp_path / "nothing.npz")


def test_pickled_arrays_are_refused(saved: tuple[Path, dict[str, np.ndarray], dict[str, Any]]) -> None:
    path, arrays, _ = saved
    arrays["t"] = np.array([object()] * 3, dtype=object)
    np.savez(path, **arrays)
    with pytest.raises(DataFormatError, match=r"demo_000.npz: field 't' cannot be read \(.*allow_pickle"):
        load_demo(path)


def test_sidecar_from_another_save_is_detected(tmp_path: Path) -> None:
    a = save_demo(make_demo(seed=1), tmp_path / "demo_000.npz")
    b = save_demo(make_demo(seed=2), tmp_path / "other.npz")
    sidecar_path(a).write_bytes(sidecar_path(b).read_bytes())
    with pytest.raises(DataFormatError, match="not from the same save"):
        load_demo(a)


class Boom(RuntimeError):
    pass


def test_failed_write_leaves_no_partial_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    real = np.lib.format.write_array
    calls = {"n": 0}

    def failing(*args: Any, **kwargs: Any) -> None:
        calls["n"] += 1
        if calls["n"] == 3:  # two members already written into the temporary archive
            raise Boom("disk full")
        real(*args, **kwargs)

    monkeypatch.setattr(np.lib.format, "write_array", failing)
    with pytest.raises(Boom):
        save_demo(make_demo(), tmp_path / "demo_000.npz")
    assert list(tmp_path.iterdir()) == []  # neither target nor temporary file


def test_failed_overwrite_keeps_the_old_pair_intact(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = save_demo(make_demo(seed=1), tmp_path / "demo_000.npz")
    before = (path.read_bytes(), sidecar_path(path).read_bytes())

    def failing_json(document: Any) -> Writer:
        def write(stream: Any) -> None:
            stream.write(b'{"half": ')
            raise Boom("killed while writing the sidecar")

        return write

    monkeypatch.setattr("vicbench.learning.demonstration.json_writer", failing_json)
    with pytest.raises(Boom):
        save_demo(make_demo(seed=2), path)
    assert (path.read_bytes(), sidecar_path(path).read_bytes()) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["demo_000.json", "demo_000.npz"]
    assert load_demo(path).metadata["seed"] == 1


def test_save_requires_npz_suffix(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"path: a demonstration file must end in '.npz'"):
        save_demo(make_demo(), tmp_path / "demo.bin")


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("t", np.zeros(1), r"t: expected shape \(N,\) with N >= 2"),
        ("x_d", np.zeros((500, 3, 1)), r"x_d: expected shape \(500, 3\)"),
        ("mode", np.full(500, 0.5), r"mode: expected integer values \[0, 1\]"),
        ("mode", np.full(500, 2), r"mode: values \[2\] are not allowed; expected one of \[0, 1\]"),
        ("admittance_level", np.full(500, 300), r"admittance_level: values must be in \[0, 1, 2\]"),
        ("xd_d", np.full((500, 3), "a"), r"xd_d: expected real numbers"),
        ("metadata", {"f": object()}, r"metadata: must be a JSON-serialisable dict"),
        ("metadata", {"nan": float("nan")}, r"metadata: must be a JSON-serialisable dict"),
    ],
)
def test_constructor_validates_naming_the_field(field: str, value: Any, message: str) -> None:
    good = make_demo()
    kwargs: dict[str, Any] = {**arrays_of(good), "metadata": good.metadata}
    kwargs[field] = value
    with pytest.raises(ConfigError, match=message):
        Demonstration(**kwargs)


def test_constructor_copies_casts_and_freezes() -> None:
    good = make_demo()
    kwargs: dict[str, Any] = {**arrays_of(good), "metadata": dict(good.metadata)}
    kwargs["mode"] = kwargs["mode"].astype(np.float64)  # integral floats are accepted and cast
    demo = Demonstration(**kwargs)
    assert demo.mode.dtype == np.int8
    kwargs["x_d"][0, 0] = 99.0
    kwargs["metadata"]["seed"] = 99
    assert demo.x_d[0, 0] != 99.0 and demo.metadata["seed"] == 0
    with pytest.raises(ValueError, match="read-only"):
        demo.t[0] = 0.0
    assert demo.n_samples == 500 and demo.duration == pytest.approx(0.499)


def test_demo_set_round_trip_and_layout(tmp_path: Path) -> None:
    demos = [make_demo(seed=i) for i in range(3)]
    written = save_demo_set(tmp_path / "demos", demos)
    assert [p.name for p in written] == ["demo_000.npz", "demo_001.npz", "demo_002.npz"]
    (tmp_path / "demos" / "README.txt").write_text("ignored")
    loaded = load_demo_set(tmp_path / "demos")
    assert [d.metadata["seed"] for d in loaded] == [0, 1, 2]
    assert all(a.content_hash() == b.content_hash() for a, b in zip(demos, loaded, strict=True))
    with pytest.raises(ConfigError, match="already holds 3 demonstration file"):
        save_demo_set(tmp_path / "demos", demos[:1])
    save_demo_set(tmp_path / "demos", demos[:2], overwrite=True)  # stale demo_002 removed
    assert [p.name for p in demo_paths(tmp_path / "demos")] == ["demo_000.npz", "demo_001.npz"]
    assert not (tmp_path / "demos" / "demo_002.json").exists()


def test_demo_set_errors(tmp_path: Path) -> None:
    with pytest.raises(DataFormatError, match="demonstration directory not found"):
        demo_paths(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(DataFormatError, match=r"no demonstration files \(expected demo_000.npz"):
        demo_paths(tmp_path / "empty")
    save_demo(make_demo(), tmp_path / "gap" / "demo_000.npz")
    save_demo(make_demo(), tmp_path / "gap" / "demo_002.npz")
    with pytest.raises(DataFormatError, match=r"numbering has gaps, missing index\(es\) \[1\]"):
        demo_paths(tmp_path / "gap")
    with pytest.raises(ConfigError, match="demos: expected at least one"):
        save_demo_set(tmp_path / "none", [])


@pytest.mark.parametrize(
    "header",
    [
        "{'descr': 'zz9', 'fortran_order': False, 'shape': (500,), }",
        "{'descr': '<f8', 'fortran_order': False, 'shape': (500,",
        "{'descr': '<f8', 'fortran_order': False, 'shape': (-5,), }",
    ],
)
def test_a_demo_with_a_damaged_npy_header_is_a_data_format_error(tmp_path: Path, header: str) -> None:
    path = save_demo(make_demo(), tmp_path / "demo_000.npz")
    replace_zip_member(path, "t.npy", npy_bytes(header, np.zeros(500).tobytes()))
    with pytest.raises(DataFormatError, match=r"demo_000.npz: field 't'"):
        load_demo(path)
