"""DisturbanceSchedule: the active set on the tick grid, against a tick-by-tick recomputation from t0, t1."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from vicbench.envs.disturbances import DisturbanceSchedule, Scheduled, first_tick_at

DT = 1e-3


@dataclass
class _Probe(Scheduled):
    """A disturbance that lifts the table by ``lift`` and pushes with ``push`` N along x while active."""

    name: str
    t0: float
    t1: float
    lift: float = 0.01
    push: float = 1.0

    def table_offset(self, t: float) -> float:
        return self.lift if self.active(t) else 0.0

    def human_force(self, t: float, x: np.ndarray, xd: np.ndarray) -> np.ndarray | None:
        return np.array([self.push, 0.0, 0.0]) if self.active(t) else None


@given(st.floats(0.0, 100.0, allow_nan=False))
def test_first_tick_at_is_the_first_tick_whose_time_reaches_t(t: float) -> None:
    i = first_tick_at(t, DT)
    assert i * DT >= t
    assert i == 0 or (i - 1) * DT < t


windows = st.lists(st.tuples(st.floats(0.0, 0.08), st.floats(0.0, 0.05)).map(lambda p: (p[0], p[0] + p[1])), max_size=4)


@given(windows, st.integers(1, 120))
def test_the_active_set_at_every_tick_is_the_brute_force_one(spans: list[tuple[float, float]], n_ticks: int) -> None:
    probes = [_Probe(f"d{i}", a, b, lift=0.01 * (i + 1), push=float(i + 1)) for i, (a, b) in enumerate(spans)]
    schedule = DisturbanceSchedule(probes, DT, n_ticks)
    pos = vel = np.zeros(3)
    for i in range(n_ticks):
        if i >= schedule.next_change:
            schedule.update(i)
        expected = [idx for idx, (a, b) in enumerate(spans) if first_tick_at(a, DT) <= i < first_tick_at(b, DT)]
        assert [idx for idx, _ in schedule.active] == expected
        t = i * DT
        lift, human, first = schedule.commands(t, pos, vel) if schedule.active else (0.0, np.zeros(3), -1)
        acting = [idx for idx in expected if probes[idx].active(t)]
        assert first == (acting[0] if acting else -1)
        assert lift == sum(probes[idx].lift for idx in acting)
        assert human[0] == sum(probes[idx].push for idx in acting)


def test_names_and_windows() -> None:
    schedule = DisturbanceSchedule([_Probe("a", 0.0105, 0.02)], DT, 100)
    assert schedule.windows == ((11, 20),)
    assert schedule.name(0) == "a" and schedule.name(-1) == ""
    assert schedule.next_change == 11
    assert not DisturbanceSchedule([], DT, 100).update(0)
