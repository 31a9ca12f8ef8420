"""What one episode leaves behind: per-tick arrays and episode facts.

An :class:`EpisodeRecord` is produced by the environments
(``env.unwrapped.episode_record()``) and consumed by the metrics, the
benchmark runner and the figures. Arrays are sampled at every control tick
(1 kHz), world frame, SI units; forces follow docs/design.md sec. 1 (the force the
environment exerts on the end-effector, +z when pressing on the table).
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from vicbench.errors import DataFormatError
from vicbench.io_atomic import atomic_write_bytes, to_jsonable

FORMAT = "vicbench.episode_record"
FORMAT_VERSION = 1


class RecordField(NamedTuple):
    """One per-tick array of the record: ``(N, *shape)`` of dtype ``kind`` (``f`` float64, ``i`` int64,
    ``b`` bool), in ``unit``, filled with ``fill`` where nothing was written."""

    name: str
    shape: tuple[int, ...]
    kind: str
    unit: str
    fill: float
    description: str


RECORD_FIELDS: tuple[RecordField, ...] = (
    RecordField("t", (), "f", "s", 0.0, "time at the start of the tick"),
    RecordField("pos", (3,), "f", "m", 0.0, "TCP position x at the start of the tick"),
    RecordField("vel", (3,), "f", "m/s", 0.0, "TCP velocity xd at the start of the tick"),
    RecordField("ref_pos", (3,), "f", "m", 0.0, "GMR reference x_d of the tick"),
    RecordField("ref_vel", (3,), "f", "m/s", 0.0, "GMR reference xd_d of the tick"),
    RecordField("ref_force", (3,), "f", "N", 0.0, "GMR reference F_d of the tick"),
    RecordField(
        "force_true", (3,), "f", "N", 0.0, "MuJoCo's sponge-table contact force during the tick (on the end-effector)"
    ),
    RecordField("force_est", (3,), "f", "N", 0.0, "the momentum observer's F_ext_hat after the tick"),
    RecordField("stiffness", (3,), "f", "N/m", 0.0, "translational stiffness k applied during the tick"),
    RecordField("tank_energy", (), "f", "J", 0.0, "energy-tank energy after the tick"),
    RecordField("phase", (), "i", "1", 0, "task phase: stroke i -> 2 i, return i -> 2 i + 1 (even = contact)"),
    RecordField("in_contact", (), "b", "1", False, "sponge and table touch after the tick"),
    RecordField(
        "disturbance", (), "i", "1", -1, "index into ``disturbance_windows`` of the active disturbance, -1 if none"
    ),
    RecordField("human_force", (3,), "f", "N", 0.0, "the human's grasp force on the end-effector during the tick"),
    RecordField("table_lift", (), "f", "m", 0.0, "commanded table lift above its height for the episode"),
    RecordField("torque_saturated", (), "b", "1", False, "some arm joint torque was saturated"),
    RecordField(
        "foam_force", (), "f", "N", 0.0, "the sponge's foam law: its normal force during the tick (0 out of contact)"
    ),
    RecordField(
        "pad_limit",
        (),
        "b",
        "1",
        False,
        "a travel or tilt limit of the pad's contact layer carried force, or a corner of the undeformed face lay "
        "below the table by the densification cap (the foam is bottomed out; the law alone does not describe it)",
    ),
)
"""The per-tick arrays, declared once: they drive the record's validation, its file's units header, the
environment's allocation (:func:`allocate_record`) and the table in docs/environments.md (:func:`record_markdown`)."""

OPTIONAL_FIELDS: frozenset[str] = frozenset({"foam_force", "pad_limit"})
"""Fields a record may be built or loaded without (an environment without the foam law, a file written before
they existed): they are then filled with their ``fill``."""

_DTYPES = {"f": np.float64, "i": np.int64, "b": np.bool_}

# name -> (trailing shape, dtype kind, unit)
ARRAY_FIELDS: dict[str, tuple[tuple[int, ...], str, str]] = {f.name: (f.shape, f.kind, f.unit) for f in RECORD_FIELDS}
"""Per-tick arrays by name (derived from :data:`RECORD_FIELDS`)."""


def allocate_record(n: int) -> dict[str, np.ndarray]:
    """Arrays for ``n`` ticks, one per :data:`RECORD_FIELDS` entry, filled with its ``fill``."""
    return {f.name: np.full((n, *f.shape), f.fill, dtype=_DTYPES[f.kind]) for f in RECORD_FIELDS}


def record_markdown() -> str:
    """The episode-record table of docs/environments.md (a test keeps the page in sync)."""
    lines = ["| field | shape | unit | meaning |", "|---|---|---|---|"]
    for f in RECORD_FIELDS:
        shape = "(N,)" if not f.shape else f"(N, {', '.join(str(s) for s in f.shape)})"
        lines.append(f"| `{f.name}` | {shape} | {f.unit} | {f.description} |")
    return "\n".join(lines)


@dataclass(frozen=True)
class EpisodeRecord:
    """One episode, tick by tick, plus what is known about it as a whole.

    Episode facts: ``safety_stop`` (bool), ``stop_time`` (s, NaN if none),
    ``stop_reason`` ("" if none), ``duration`` (s, the nominal task length),
    ``strokes`` (list of ((x0, y0), (x1, y1)) cleaning segments on the table,
    m), ``pad_size`` ((x, y), m), ``wipe_force`` (minimum normal force that
    counts as wiping, N), ``tank_eps`` (J), ``force_max`` (N per axis),
    ``disturbance_windows`` (list of dicts with ``name``, ``t0``, ``t1``),
    ``meta`` (free-form JSON-able dict: policy, condition, seed, versions).
    """

    t: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    ref_pos: np.ndarray
    ref_vel: np.ndarray
    ref_force: np.ndarray
    force_true: np.ndarray
    force_est: np.ndarray
    stiffness: np.ndarray
    tank_energy: np.ndarray
    phase: np.ndarray
    in_contact: np.ndarray
    disturbance: np.ndarray
    human_force: np.ndarray
    table_lift: np.ndarray
    torque_saturated: np.ndarray
    foam_force: np.ndarray | None = None
    pad_limit: np.ndarray | None = None
    safety_stop: bool = False
    stop_time: float = float("nan")
    stop_reason: str = ""
    duration: float = 0.0
    strokes: tuple[tuple[tuple[float, float], tuple[float, float]], ...] = ()
    pad_size: tuple[float, float] = (0.10, 0.07)
    wipe_force: float = 5.0
    tank_eps: float = 0.4
    force_max: tuple[float, float, float] = (60.0, 60.0, 60.0)
    disturbance_windows: tuple[dict[str, Any], ...] = ()
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for f in RECORD_FIELDS:
            if f.name in OPTIONAL_FIELDS and getattr(self, f.name) is None:
                t = self.t if isinstance(self.t, np.ndarray) else np.zeros(0)
                object.__setattr__(self, f.name, np.full((t.shape[0], *f.shape), f.fill, dtype=_DTYPES[f.kind]))
        n = None
        for name, (shape, kind, _unit) in ARRAY_FIELDS.items():
            arr = getattr(self, name)
            if not isinstance(arr, np.ndarray):
                raise DataFormatError(f"EpisodeRecord.{name}: expected a numpy array, got {type(arr).__name__}")
            if arr.shape[1:] != shape or arr.ndim != 1 + len(shape):
                raise DataFormatError(f"EpisodeRecord.{name}: expected shape (N, {shape}), got {arr.shape}")
            if n is None:
                n = arr.shape[0]
            elif arr.shape[0] != n:
                raise DataFormatError(f"EpisodeRecord.{name}: length {arr.shape[0]} differs from t's {n}")
            if kind == "f" and not np.all(np.isfinite(arr)):
                raise DataFormatError(f"EpisodeRecord.{name}: contains NaN or inf")

    @property
    def steps(self) -> int:
        """Number of control ticks recorded."""
        return int(self.t.shape[0])

    def facts(self) -> dict[str, Any]:
        """The episode-level facts as a JSON-able dict."""
        out: dict[str, Any] = {}
        for f in fields(self):
            if f.name in ARRAY_FIELDS:
                continue
            value = getattr(self, f.name)
            out[f.name] = to_jsonable(value)
        return out

    def save(self, path: str | Path) -> None:
        """Write ``path`` (.npz, arrays and facts) atomically."""
        buf = io.BytesIO()
        header = {"format": FORMAT, "version": FORMAT_VERSION, "units": {k: v[2] for k, v in ARRAY_FIELDS.items()}}
        np.savez_compressed(
            buf,
            **{k: getattr(self, k) for k in ARRAY_FIELDS},
            __header__=np.array(json.dumps(header)),
            __facts__=np.array(json.dumps(self.facts())),
        )
        atomic_write_bytes(Path(path), buf.getvalue())

    @classmethod
    def load(cls, path: str | Path) -> EpisodeRecord:
        """Read a record written by :meth:`save`; a malformed file raises :class:`DataFormatError`."""
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as z:
                header = json.loads(str(z["__header__"]))
                facts = json.loads(str(z["__facts__"]))
                arrays = {k: z[k] for k in ARRAY_FIELDS if k in z.files or k not in OPTIONAL_FIELDS}
        except (OSError, KeyError, ValueError) as exc:
            raise DataFormatError(f"{path}: not a readable episode record ({exc})") from exc
        if header.get("format") != FORMAT or header.get("version") != FORMAT_VERSION:
            raise DataFormatError(f"{path}: format {header.get('format')!r} v{header.get('version')!r} unsupported")
        facts["strokes"] = tuple(tuple(tuple(p) for p in s) for s in facts.get("strokes", ()))
        facts["pad_size"] = tuple(facts.get("pad_size", (0.10, 0.07)))
        facts["force_max"] = tuple(facts.get("force_max", (60.0, 60.0, 60.0)))
        facts["disturbance_windows"] = tuple(facts.get("disturbance_windows", ()))
        facts["stop_time"] = float("nan") if facts.get("stop_time") is None else float(facts["stop_time"])
        return cls(**arrays, **facts)
