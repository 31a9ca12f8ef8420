"""The paper's scripted disturbances (Fig. 6; docs/design.md sec. 6) as small declarative objects.

Each spec says *what* happens (type and parameters) and *when* (a task phase
plus a delay into it, or an absolute time ``at``). At reset the environment
turns each spec into a :class:`Scheduled` disturbance with concrete numbers,
drawn uniformly from the spec's ranges when randomisation is on (seeded by
``reset(seed=...)``), and calls it every tick:

* :class:`TableLift`: one lift of ``amplitude`` m at ``speed`` m/s and back
  down at the same speed, with an optional hold at the top; every ramp starts
  and stops with bounded acceleration and jerk.
* :class:`TableShake`: repeated lifting and lowering,
  ``offset = A (1 - cos(2 pi f tau)) / 2`` for ``duration`` s.
* :class:`HumanStop`: a human grabs the end-effector and holds it along
  ``axis``: a stiff, damped grasp ``F = s(t) (K (p_grab - x) - D xd)`` on that
  axis, applied to the tool as a physical force (``s`` ramps in and out).

Table motion is commanded to the table's driven slide joint; the robot only
feels it through the contact.
"""

from __future__ import annotations

import importlib.resources
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from vicbench.errors import ConfigError
from vicbench.validation import check_range

AXES = {"x": 0, "y": 1, "z": 2}


def _check_range_pair(name: str, pair: tuple[float, float] | None, low: float, high: float) -> None:
    if pair is None:
        return
    if len(pair) != 2 or not (low <= pair[0] <= pair[1] <= high):
        raise ConfigError(f"{name}: expected (low, high) with {low} <= low <= high <= {high}, got {pair!r}")


def _draw(value: float, pair: tuple[float, float] | None, rng: np.random.Generator | None) -> float:
    if rng is None or pair is None:
        return float(value)
    return float(rng.uniform(pair[0], pair[1]))


@dataclass(frozen=True)
class _Timing:
    """Where a disturbance starts: ``delay`` s into ``phase``, or at absolute time ``at``."""

    phase: int = 0
    delay: float = 0.3
    at: float | None = None

    def _check_timing(self, kind: str) -> None:
        if not isinstance(self.phase, int) or self.phase < 0:
            raise ConfigError(f"{kind}.phase: expected a phase index >= 0, got {self.phase!r}")
        check_range(f"{kind}.delay", self.delay, 0.0, 600.0)
        if self.at is not None:
            check_range(f"{kind}.at", self.at, 0.0, 3600.0)

    def start_time(self, windows: list[tuple[float, float]]) -> float:
        if self.at is not None:
            return float(self.at)
        if self.phase >= len(windows):
            raise ConfigError(
                f"phase: {self.phase} is beyond the reference's {len(windows)} phases (0..{len(windows) - 1})"
            )
        return windows[self.phase][0] + self.delay


class Scheduled:
    """A disturbance with concrete numbers and times, evaluated every tick."""

    name: str
    t0: float
    t1: float

    def table_offset(self, t: float) -> float:
        """Commanded table lift at time t, m."""
        return 0.0

    def human_force(self, t: float, x: np.ndarray, xd: np.ndarray) -> np.ndarray | None:
        """Force of a human on the end-effector at time t (world frame, N), or None."""
        return None

    def active(self, t: float) -> bool:
        return self.t0 <= t < self.t1

    def describe(self) -> dict[str, Any]:
        return {"name": self.name, "t0": self.t0, "t1": self.t1}


@dataclass(frozen=True)
class TableLift(_Timing):
    """A single table lift and lowering (paper disturbances 1 and 2).

    The table rises by ``amplitude`` m at ``speed`` m/s, holds ``hold`` s and comes back down the same
    way. Each ramp starts and ends smoothly: the velocity blends in and out along a half cosine over
    ``T_b = max(pi V / (2 a_max), pi sqrt(V / (2 j_max)))``, so the commanded acceleration never exceeds
    ``max_acceleration`` m/s^2 and the jerk never exceeds ``max_jerk`` m/s^3 (the paper gives A and V
    only; the limits are ours: 0.1 g and 20 m/s^3, a person or a lifting table moving a table top
    without jolts). A ramp too short to reach ``speed`` peaks lower.
    """

    type: ClassVar[str] = "table_lift"
    name: str = "table_lift"
    amplitude: float = 0.12
    speed: float = 0.04
    hold: float = 0.0
    max_acceleration: float = 1.0
    max_jerk: float = 20.0
    amplitude_range: tuple[float, float] | None = None
    speed_range: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        self._check_timing("TableLift")
        check_range("TableLift.amplitude", self.amplitude, 0.0, 0.3)
        check_range("TableLift.speed", self.speed, 1e-3, 1.0)
        check_range("TableLift.hold", self.hold, 0.0, 60.0)
        check_range("TableLift.max_acceleration", self.max_acceleration, 0.01, 100.0)
        check_range("TableLift.max_jerk", self.max_jerk, 0.1, 1e4)
        _check_range_pair("TableLift.amplitude_range", self.amplitude_range, 0.0, 0.3)
        _check_range_pair("TableLift.speed_range", self.speed_range, 1e-3, 1.0)

    def schedule(self, windows: list[tuple[float, float]], rng: np.random.Generator | None) -> Scheduled:
        return _ScheduledLift(
            self.name,
            self.start_time(windows),
            _draw(self.amplitude, self.amplitude_range, rng),
            _draw(self.speed, self.speed_range, rng),
            self.hold,
            self.max_acceleration,
            self.max_jerk,
        )


class _SmoothRamp:
    """Travel ``distance`` m at cruise ``speed`` m/s with half-cosine velocity blends of ``blend`` s at both ends."""

    def __init__(self, distance: float, speed: float, blend: float) -> None:
        if distance <= 0.0:
            self.duration, self.speed, self.blend, self.distance = 0.0, speed, blend, 0.0
            return
        if distance < speed * blend:  # too short to cruise: blends only, at a lower peak speed
            speed = distance / blend
        self.distance, self.speed, self.blend = distance, speed, blend
        self.duration = distance / speed + blend

    def _blend_in(self, tau: float) -> float:
        b = self.blend
        return self.speed * (0.5 * tau - b / (2.0 * math.pi) * math.sin(math.pi * tau / b))

    def position(self, tau: float) -> float:
        """Distance travelled ``tau`` s into the ramp."""
        if tau <= 0.0:
            return 0.0
        if tau >= self.duration:
            return self.distance
        if tau < self.blend:
            return self._blend_in(tau)
        if tau <= self.duration - self.blend:
            return self.speed * (0.5 * self.blend + (tau - self.blend))
        return self.distance - self._blend_in(self.duration - tau)


class _ScheduledLift(Scheduled):
    def __init__(
        self,
        name: str,
        t0: float,
        amplitude: float,
        speed: float,
        hold: float,
        max_acceleration: float = 1.0,
        max_jerk: float = 20.0,
    ) -> None:
        self.name, self.t0, self.amplitude, self.speed, self.hold = name, t0, amplitude, speed, hold
        blend = max(math.pi * speed / (2.0 * max_acceleration), math.pi * math.sqrt(speed / (2.0 * max_jerk)))
        self.ramp = _SmoothRamp(amplitude, speed, blend)
        self.rise = self.ramp.duration
        self.t1 = t0 + 2 * self.rise + hold

    def table_offset(self, t: float) -> float:
        tau = t - self.t0
        if tau <= 0.0 or t >= self.t1:
            return 0.0
        if tau < self.rise:
            return self.ramp.position(tau)
        if tau < self.rise + self.hold:
            return self.amplitude
        return self.amplitude - self.ramp.position(tau - self.rise - self.hold)

    def describe(self) -> dict[str, Any]:
        return {**super().describe(), "type": "table_lift", "amplitude": self.amplitude, "speed": self.speed}


@dataclass(frozen=True)
class TableShake(_Timing):
    """Repeated table lifting and lowering (paper disturbances 3 and 4)."""

    type: ClassVar[str] = "table_shake"
    name: str = "table_shake"
    amplitude: float = 0.09
    frequency: float = 0.8
    duration: float = 4.0
    amplitude_range: tuple[float, float] | None = None
    frequency_range: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        self._check_timing("TableShake")
        check_range("TableShake.amplitude", self.amplitude, 0.0, 0.3)
        check_range("TableShake.frequency", self.frequency, 0.01, 10.0)
        check_range("TableShake.duration", self.duration, 0.0, 600.0)
        _check_range_pair("TableShake.amplitude_range", self.amplitude_range, 0.0, 0.3)
        _check_range_pair("TableShake.frequency_range", self.frequency_range, 0.01, 10.0)

    def schedule(self, windows: list[tuple[float, float]], rng: np.random.Generator | None) -> Scheduled:
        return _ScheduledShake(
            self.name,
            self.start_time(windows),
            _draw(self.amplitude, self.amplitude_range, rng),
            _draw(self.frequency, self.frequency_range, rng),
            self.duration,
        )


class _ScheduledShake(Scheduled):
    def __init__(self, name: str, t0: float, amplitude: float, frequency: float, duration: float) -> None:
        self.name, self.t0, self.amplitude, self.frequency = name, t0, amplitude, frequency
        # Whole cycles only, so the table ends where it started.
        cycles = max(1, round(duration * frequency))
        self.t1 = t0 + cycles / frequency

    def table_offset(self, t: float) -> float:
        if not self.active(t):
            return 0.0
        return 0.5 * self.amplitude * (1.0 - math.cos(2.0 * math.pi * self.frequency * (t - self.t0)))

    def describe(self) -> dict[str, Any]:
        return {**super().describe(), "type": "table_shake", "amplitude": self.amplitude, "frequency": self.frequency}


@dataclass(frozen=True)
class HumanStop(_Timing):
    """A human grabs and stops the end-effector (paper disturbances 5 and 6)."""

    type: ClassVar[str] = "human_stop"
    name: str = "human_stop"
    duration: float = 1.5
    axis: str = "x"
    stiffness: float = 2000.0
    damping: float = 80.0
    ramp: float = 0.1
    duration_range: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        self._check_timing("HumanStop")
        check_range("HumanStop.duration", self.duration, 0.01, 60.0)
        if self.axis not in AXES:
            raise ConfigError(f"HumanStop.axis: expected one of {sorted(AXES)}, got {self.axis!r}")
        check_range("HumanStop.stiffness", self.stiffness, 0.0, 1e5)
        check_range("HumanStop.damping", self.damping, 0.0, 1e4)
        check_range("HumanStop.ramp", self.ramp, 0.0, 5.0)
        _check_range_pair("HumanStop.duration_range", self.duration_range, 0.01, 60.0)

    def schedule(self, windows: list[tuple[float, float]], rng: np.random.Generator | None) -> Scheduled:
        return _ScheduledStop(
            self.name,
            self.start_time(windows),
            _draw(self.duration, self.duration_range, rng),
            AXES[self.axis],
            self.stiffness,
            self.damping,
            self.ramp,
        )


class _ScheduledStop(Scheduled):
    def __init__(
        self, name: str, t0: float, duration: float, axis: int, stiffness: float, damping: float, ramp: float
    ) -> None:
        self.name, self.t0, self.t1 = name, t0, t0 + duration
        self.axis, self.stiffness, self.damping, self.ramp = axis, stiffness, damping, ramp
        self.grab: float | None = None

    def _scale(self, t: float) -> float:
        if not self.active(t):
            return 0.0
        if self.ramp <= 0.0:
            return 1.0
        return min(1.0, (t - self.t0) / self.ramp, (self.t1 - t) / self.ramp)

    def human_force(self, t: float, x: np.ndarray, xd: np.ndarray) -> np.ndarray | None:
        if not self.active(t):
            return None
        if self.grab is None:
            self.grab = float(x[self.axis])
        f = np.zeros(3)
        a = self.axis
        f[a] = self._scale(t) * (self.stiffness * (self.grab - x[a]) - self.damping * xd[a])
        return f

    def describe(self) -> dict[str, Any]:
        return {**super().describe(), "type": "human_stop", "axis": "xyz"[self.axis], "grab": self.grab}


DisturbanceSpec = TableLift | TableShake | HumanStop
DISTURBANCE_TYPES: dict[str, type] = {cls.type: cls for cls in (TableLift, TableShake, HumanStop)}


MAX_DISTURBANCES: int = 256
"""Most disturbances one program may hold (the paper's has six; each costs work on every tick)."""

MAX_DISTURBANCE_FILE_BYTES: int = 1024 * 1024
"""Largest disturbance YAML file read (1 MiB: thousands of entries' worth, refused before parsing)."""


def check_program_size(count: int, where: str) -> None:
    """Refuse a program of more than :data:`MAX_DISTURBANCES` disturbances (:class:`ConfigError` naming ``where``)."""
    if count > MAX_DISTURBANCES:
        raise ConfigError(f"{where}: {count} disturbances, more than the {MAX_DISTURBANCES} a program may hold")


def disturbance_from_mapping(mapping: dict[str, Any]) -> DisturbanceSpec:
    """Build a spec from ``{"type": "table_lift", ...}`` (as in YAML); unknown keys are rejected."""
    from vicbench.config_loading import from_mapping

    if not isinstance(mapping, dict) or "type" not in mapping:
        raise ConfigError(f"disturbance: expected a mapping with a 'type' key, got {mapping!r}")
    kind = mapping["type"]
    if kind not in DISTURBANCE_TYPES:
        raise ConfigError(f"disturbance.type: {kind!r} is not one of {sorted(DISTURBANCE_TYPES)}")
    body = {k: v for k, v in mapping.items() if k != "type"}
    return from_mapping(DISTURBANCE_TYPES[kind], body, f"disturbance[{kind}]")


def load_disturbances(path: str | Path) -> tuple[DisturbanceSpec, ...]:
    """Read a disturbance program from YAML: ``disturbances: [{type: ..., ...}, ...]``."""
    from vicbench.config_loading import load_yaml

    data = load_yaml(path, max_bytes=MAX_DISTURBANCE_FILE_BYTES)
    if not isinstance(data, dict) or not isinstance(data.get("disturbances"), list):
        raise ConfigError(f"{path}: expected a mapping with a 'disturbances' list")
    check_program_size(len(data["disturbances"]), str(path))
    return tuple(disturbance_from_mapping(item) for item in data["disturbances"])


def paper_yaml_path() -> Path:
    """The shipped YAML of the paper's program (``envs/disturbances_paper.yaml``)."""
    return Path(str(importlib.resources.files("vicbench.envs") / "disturbances_paper.yaml"))


def paper_disturbances(n_strokes: int = 6) -> tuple[DisturbanceSpec, ...]:
    """The six disturbances of Fig. 6, in the paper's order, with its measured parameter spans as ranges."""
    last_return = 2 * (n_strokes - 1) - 1
    return (
        TableLift(
            name="1_slow_lift", phase=0, delay=0.3, amplitude=0.124, speed=0.044,
            amplitude_range=(0.120, 0.128), speed_range=(0.040, 0.047),
        ),
        TableLift(
            name="2_fast_lift", phase=2, delay=1.0, amplitude=0.130, speed=0.121,
            amplitude_range=(0.116, 0.144), speed_range=(0.116, 0.126),
        ),
        TableShake(
            name="3_low_freq_shake", phase=4, delay=0.8, amplitude=0.087, frequency=0.77, duration=3.9,
            amplitude_range=(0.076, 0.099), frequency_range=(0.68, 0.86),
        ),
        TableShake(
            name="4_high_freq_shake", phase=6, delay=0.8, amplitude=0.043, frequency=2.12, duration=3.8,
            amplitude_range=(0.042, 0.044), frequency_range=(2.00, 2.24),
        ),
        HumanStop(name="5_human_stop_stroke", phase=8, delay=2.0, duration=1.5, duration_range=(1.0, 2.0)),
        HumanStop(name="6_human_stop_free", phase=last_return, delay=0.6, duration=1.0, duration_range=(0.8, 1.2)),
    )  # fmt: skip


def disturbance_program(
    condition: str, disturbances: Sequence[DisturbanceSpec | dict[str, Any]] | str | Path | None, n_strokes: int
) -> tuple[DisturbanceSpec, ...]:
    """The specs an environment runs: ``disturbances`` (specs, mappings or a YAML path) or the condition's own.

    ``None`` gives none for ``"nominal"`` and the paper's six otherwise.
    """
    if isinstance(disturbances, (str, Path)):
        return load_disturbances(disturbances)
    if disturbances is not None:
        if isinstance(disturbances, (bytes, Mapping)) or not isinstance(disturbances, Sequence):
            raise ConfigError(
                "disturbances: expected a list of disturbance specs or mappings, a YAML path or None, "
                f"got {type(disturbances).__name__} {disturbances!r}"
            )
        check_program_size(len(disturbances), "disturbances")
        out = []
        paper = {d.name: d for d in paper_disturbances(n_strokes)}
        for i, d in enumerate(disturbances):
            if isinstance(d, str):  # one of the paper's six, by name
                if d not in paper:
                    raise ConfigError(f"disturbances[{i}]: no paper disturbance {d!r}; names: {', '.join(paper)}")
                out.append(paper[d])
            elif isinstance(d, Mapping):
                out.append(disturbance_from_mapping(dict(d)))
            elif isinstance(d, (TableLift, TableShake, HumanStop)):
                out.append(d)
            else:
                raise ConfigError(
                    f"disturbances[{i}]: expected a TableLift/TableShake/HumanStop or a mapping such as "
                    f"{{'type': 'table_lift', 'phase': 0}}, got {type(d).__name__} {d!r}"
                )
        return tuple(out)
    if condition == "nominal":
        return ()
    return paper_disturbances(n_strokes)


def first_tick_at(t: float, dt: float) -> int:
    """The first tick i >= 0 with ``i * dt >= t`` (the float product the tick loop computes)."""
    i = max(0, math.ceil(t / dt))
    while i > 0 and (i - 1) * dt >= t:
        i -= 1
    while i * dt < t:
        i += 1
    return i


class DisturbanceSchedule:
    """An episode's scheduled disturbances on the tick grid: which act at tick ``i``, and what they command.

    A disturbance acts on the ticks ``[first_tick_at(t0), first_tick_at(t1))``. The active set is recomputed
    only at the ticks where it changes (:attr:`next_change`), so an undisturbed tick costs one comparison.

    Args:
        scheduled: the episode's disturbances, with concrete numbers and times.
        dt: the tick, s.
        n_ticks: the episode's length in ticks (later changes are never reached).
    """

    def __init__(self, scheduled: Sequence[Scheduled], dt: float, n_ticks: int) -> None:
        self.scheduled: tuple[Scheduled, ...] = tuple(scheduled)
        self.dt = dt
        self.windows: tuple[tuple[int, int], ...] = tuple(
            (first_tick_at(d.t0, dt), first_tick_at(d.t1, dt)) for d in self.scheduled
        )
        """Per disturbance, its first tick and the first tick after it."""
        changes: set[int] = set()
        for window in self.windows:
            changes.update(window)
        self._changes = sorted(c for c in changes if c < n_ticks)
        self._n_ticks = n_ticks
        self.next_change = self._changes.pop(0) if self._changes else n_ticks
        """The next tick at which :meth:`update` must run."""
        self.active: list[tuple[int, Scheduled]] = []
        """(index, disturbance) of those acting since the last :meth:`update`."""

    def update(self, i: int) -> bool:
        """Recompute the active set for tick ``i`` (call when ``i >= next_change``); True if any acts."""
        w = self.windows
        self.active = [(idx, d) for idx, d in enumerate(self.scheduled) if w[idx][0] <= i < w[idx][1]]
        self.next_change = self._changes.pop(0) if self._changes else self._n_ticks
        return bool(self.active)

    def commands(self, t: float, pos: np.ndarray, vel: np.ndarray) -> tuple[float, np.ndarray, int]:
        """The active disturbances at time ``t`` (TCP at ``pos``, ``vel``): table lift (m), human force (3,) (N)
        and the index of the first one in its window (-1 if none)."""
        lift = 0.0
        human = np.zeros(3)
        first = -1
        for idx, d in self.active:
            off = d.table_offset(t)
            if off:
                lift += off
            f = d.human_force(t, pos, vel)
            if f is not None:
                human += f
            if first < 0 and d.active(t):
                first = idx
        return lift, human, first

    def name(self, index: int) -> str:
        """The name of disturbance ``index`` ("" for -1)."""
        return self.scheduled[index].name if index >= 0 else ""
