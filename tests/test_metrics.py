"""Known-answer tests of the episode metrics on synthetic records."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import assert_close
from hypothesis import given, settings
from hypothesis import strategies as st

from vicbench.episode_record import ARRAY_FIELDS, EpisodeRecord
from vicbench.metrics import (
    METRICS,
    compute_metrics,
    metric_names,
    metrics_markdown,
    runs,
    stick_events,
    stick_slip_intensity,
    window_metrics,
    wiped_fraction,
)

DT = 1e-3


def make_record(n: int = 1000, **overrides) -> EpisodeRecord:
    """A quiet record of ``n`` ticks in one contact phase; ``overrides`` replace arrays or facts."""
    arrays = {}
    for name, (shape, kind, _unit) in ARRAY_FIELDS.items():
        dtype = {"f": np.float64, "i": np.int64, "b": bool}[kind]
        arrays[name] = np.zeros((n, *shape), dtype=dtype)
    arrays["t"] = np.arange(n) * DT
    arrays["in_contact"][:] = True
    arrays["disturbance"][:] = -1
    arrays["stiffness"][:] = 200.0
    arrays["tank_energy"][:] = 0.5
    facts = {"duration": n * DT}
    for k, v in overrides.items():
        (arrays if k in ARRAY_FIELDS else facts)[k] = v
    return EpisodeRecord(**arrays, **facts)


# --- table ------------------------------------------------------------------------------------------


def test_compute_metrics_returns_every_declared_metric_in_order_with_its_kind() -> None:
    values = compute_metrics(make_record())
    assert tuple(values) == metric_names()
    py = {"float": float, "int": int, "bool": bool, "str": str}
    for m in METRICS:
        assert type(values[m.name]) is py[m.kind], m.name


def test_metric_table_markdown_lists_every_metric_with_unit() -> None:
    md = metrics_markdown()
    assert md.startswith("| metric | unit | definition |")
    for m in METRICS:
        assert f"| `{m.name}` | {m.unit} |" in md
    assert len({m.name for m in METRICS}) == len(METRICS)


# --- tracking -----------------------------------------------------------------------------------------


def test_constant_position_error_gives_its_norm_as_rmse_split_by_phase() -> None:
    n = 1000
    ref = np.zeros((n, 3))
    pos = np.tile([0.03, 0.04, 0.0], (n, 1))  # |e| = 0.05 m in contact
    phase = np.zeros(n, dtype=np.int64)
    phase[600:] = 1
    pos[600:] = [0.0, 0.0, 0.01]  # |e| = 0.01 m in free motion
    v = compute_metrics(make_record(n, pos=pos, ref_pos=ref, phase=phase))
    assert_close(v["pos_rmse_contact"], 0.05, rtol=1e-12, what="contact")
    assert_close(v["pos_rmse_free"], 0.01, rtol=1e-12, what="free")
    assert_close(v["pos_rmse"], math.sqrt(0.6 * 0.05**2 + 0.4 * 0.01**2), rtol=1e-12, what="all")


def test_force_errors_use_true_force_along_z_in_contact_phases_only() -> None:
    n = 1000
    ref = np.tile([0.0, 0.0, 20.0], (n, 1))
    f = ref.copy()
    f[:, 2] += np.where(np.arange(n) % 2 == 0, 2.0, -2.0)  # +-2 N alternating
    f[:, 0] = 7.0  # x error is not part of the z metrics
    phase = np.zeros(n, dtype=np.int64)
    phase[500:] = 1
    f[500:, 2] = 100.0  # free phase: ignored
    v = compute_metrics(make_record(n, force_true=f, ref_force=ref, force_est=np.zeros((n, 3)), phase=phase))
    assert_close(v["force_rmse_z"], 2.0, rtol=1e-12, what="rmse")
    assert_close(v["force_mae_z"], 2.0, rtol=1e-12, what="mae")
    assert abs(v["force_bias_z"]) < 1e-12


def test_force_bias_sign_tells_under_from_over_pressing() -> None:
    n = 200
    ref = np.tile([0.0, 0.0, 15.0], (n, 1))
    under = compute_metrics(make_record(n, force_true=ref - np.array([0.0, 0.0, 5.0]), ref_force=ref))
    over = compute_metrics(make_record(n, force_true=ref + np.array([0.0, 0.0, 3.0]), ref_force=ref))
    assert_close(under["force_bias_z"], -5.0, rtol=1e-12, what="under")
    assert_close(over["force_rmse_z"], 3.0, rtol=1e-12, what="over")


def test_no_contact_phase_gives_nan_contact_metrics() -> None:
    n = 100
    v = compute_metrics(make_record(n, phase=np.ones(n, dtype=np.int64)))
    assert math.isnan(v["force_rmse_z"]) and math.isnan(v["pos_rmse_contact"])
    assert v["pos_rmse_free"] == 0.0


def test_peak_force_is_max_abs_over_axes_and_limit_steps_count_ticks() -> None:
    n = 100
    f = np.zeros((n, 3))
    f[10] = [-70.0, 10.0, 20.0]
    f[20] = [0.0, 0.0, 61.0]
    f[30] = [0.0, -59.0, 0.0]
    v = compute_metrics(make_record(n, force_true=f))
    assert v["peak_force"] == 70.0
    assert v["peak_force_z"] == 61.0
    assert v["force_limit_steps"] == 2


# --- completion and stop -----------------------------------------------------------------------------


def test_tangential_error_excludes_the_intended_z_offset_and_free_motion() -> None:
    n = 1000
    pos = np.tile([0.003, 0.004, 0.02], (n, 1))  # 2 cm above x_d (pressing), 5 mm off in the plane
    phase = np.zeros(n, dtype=np.int64)
    phase[800:] = 1
    pos[800:] = [0.1, 0.0, 0.0]  # a large free-motion error must not count
    in_contact = np.ones(n, dtype=bool)
    in_contact[700:800] = False  # nor the ticks of the stroke spent off the table
    pos[700:800] = [0.05, 0.0, 0.0]
    v = compute_metrics(make_record(n, pos=pos, phase=phase, in_contact=in_contact))
    assert_close(v["tangential_rmse_contact"], 0.005, rtol=1e-12, what="in-plane error")
    assert v["pos_rmse_contact"] > 0.02


def test_time_above_fmax_and_contact_losses_count_what_they_say() -> None:
    n = 3000
    force = np.zeros((n, 3))
    force[:, 2] = 20.0
    force[1000:1040, 2] = 75.0  # 40 ms above F_max = 60 N
    force[2000:2010, 0] = -61.0  # 10 ms above on x
    phase = np.zeros(n, dtype=np.int64)
    phase[1500:] = 1
    phase[2500:] = 2
    in_contact = np.ones(n, dtype=bool)
    in_contact[:100] = False  # before touch-down: not a loss
    in_contact[300:310] = False  # 10 ms off: a loss
    in_contact[400:403] = False  # 3 ms flicker: not a loss
    in_contact[1400:1500] = False  # lift-off at the stroke's end: not a loss
    force[1380:1400, 2] = 0.5  # the light flicker before lift-off: not a loss either
    in_contact[1385:1392] = False
    in_contact[1500:2500] = False  # free return
    in_contact[2700:2800] = False  # a loss in the second stroke
    v = compute_metrics(make_record(n, force_true=force, phase=phase, in_contact=in_contact))
    assert_close(v["time_above_fmax"], 0.050, rtol=1e-9, what="time above F_max")
    assert v["force_limit_steps"] == 50
    assert v["contact_losses"] == 2


def test_success_needs_completion_no_stop_and_most_strokes_tracked() -> None:
    n_strokes, per = 5, 400
    n = 2 * n_strokes * per
    phase = np.repeat(np.arange(2 * n_strokes), per)
    ref = np.zeros((n, 3))
    ref[:, 2] = 18.0
    force = ref.copy()
    strokes = tuple(((0.0, 0.0), (0.1, 0.0)) for _ in range(n_strokes))
    base = {"phase": phase, "ref_force": ref, "strokes": strokes}
    ok = compute_metrics(make_record(n, force_true=force, **base))
    assert ok["strokes_tracked"] == 5 and ok["success"] is True
    one_off = force.copy()
    one_off[phase == 4, 2] = 18.0 + 5.5  # one stroke out of the 5 N band: 4/5 = 80 % still succeeds
    v = compute_metrics(make_record(n, force_true=one_off, **base))
    assert v["strokes_tracked"] == 4 and v["success"] is True
    two_off = one_off.copy()
    two_off[phase == 6, 2] = 18.0 - 6.0
    v = compute_metrics(make_record(n, force_true=two_off, **base))
    assert v["strokes_tracked"] == 3 and v["success"] is False
    stopped = compute_metrics(make_record(n, force_true=force, safety_stop=True, stop_time=1.0, **base))
    assert stopped["success"] is False
    short = compute_metrics(make_record(n, force_true=force, duration=2 * n * DT, **base))
    assert short["success"] is False


def test_completed_fraction_full_stopped_and_undefined() -> None:
    full = compute_metrics(make_record(1000))
    assert full["completed_fraction"] == 1.0 and full["recorded_time"] == pytest.approx(1.0)
    assert math.isnan(full["stop_time"]) and full["stop_reason"] == "" and full["safety_stop"] is False
    stopped = compute_metrics(
        make_record(500, duration=1.0, safety_stop=True, stop_time=0.4995, stop_reason="force_limit")
    )
    assert_close(stopped["completed_fraction"], 0.5, rtol=1e-12, what="half")
    assert stopped["safety_stop"] is True and stopped["stop_time"] == 0.4995
    assert stopped["stop_reason"] == "force_limit"
    assert math.isnan(compute_metrics(make_record(10, duration=0.0))["completed_fraction"])


# --- wiped area ------------------------------------------------------------------------------------


STROKE = ((0.0, 0.0), (0.5, 0.0))
PAD = (0.10, 0.07)


def _along(n: int, x0: float = 0.0, x1: float = 0.5, y: float = 0.0) -> np.ndarray:
    s = np.linspace(0.0, 1.0, n)
    return np.column_stack((x0 + s * (x1 - x0), np.full(n, y)))


def test_stroke_fully_pressed_is_fully_wiped() -> None:
    assert wiped_fraction([STROKE], PAD, _along(5000), np.ones(5000, dtype=bool)) == 1.0


def test_fast_sparse_ticks_are_joined_so_no_holes_appear() -> None:
    assert wiped_fraction([STROKE], PAD, _along(6), np.ones(6, dtype=bool)) == 1.0


def test_half_the_stroke_pressed_gives_the_geometric_fraction() -> None:
    # Pad centre presses over x in [0, 0.25]: covered length 0.25 + a_x out of 0.5 + a_x (same width).
    n = 5000
    pressing = np.arange(n) < n // 2
    got = wiped_fraction([STROKE], PAD, _along(n), pressing)
    expected = (0.25 + PAD[0]) / (0.5 + PAD[0])
    assert abs(got - expected) <= 2 * 0.005 / (0.5 + PAD[0])  # one raster cell at each end


def test_one_of_two_equal_strokes_wiped_gives_one_half() -> None:
    strokes = [STROKE, ((0.0, -0.07), (0.5, -0.07))]
    assert wiped_fraction(strokes, PAD, _along(5000), np.ones(5000, dtype=bool)) == pytest.approx(0.5, abs=0.02)


def test_pad_off_the_path_or_not_pressing_wipes_nothing() -> None:
    off = _along(2000, y=0.2)
    assert wiped_fraction([STROKE], PAD, off, np.ones(2000, dtype=bool)) == 0.0
    assert wiped_fraction([STROKE], PAD, _along(2000), np.zeros(2000, dtype=bool)) == 0.0
    assert math.isnan(wiped_fraction([], PAD, _along(10), np.ones(10, dtype=bool)))


def test_wiped_fraction_in_compute_metrics_needs_contact_and_wipe_force() -> None:
    n = 2000
    pos = np.zeros((n, 3))
    pos[:, :2] = _along(n)
    force = np.tile([0.0, 0.0, 10.0], (n, 1))
    rec = make_record(n, pos=pos, force_true=force, strokes=(STROKE,), pad_size=PAD, wipe_force=5.0)
    assert compute_metrics(rec)["wiped_fraction"] == 1.0
    weak = make_record(n, pos=pos, force_true=force * 0.4, strokes=(STROKE,), pad_size=PAD, wipe_force=5.0)
    assert compute_metrics(weak)["wiped_fraction"] == 0.0
    lifted = make_record(n, pos=pos, force_true=force, strokes=(STROKE,), in_contact=np.zeros(n, dtype=bool))
    assert compute_metrics(lifted)["wiped_fraction"] == 0.0


@settings(max_examples=25, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-0.2, 0.7), st.floats(-0.2, 0.2), st.booleans()), min_size=1, max_size=40),
)
def test_wiped_fraction_is_a_fraction(points: list[tuple[float, float, bool]]) -> None:
    xy = np.array([(x, y) for x, y, _ in points])
    pressing = np.array([p for _, _, p in points])
    got = wiped_fraction([STROKE], PAD, xy, pressing)
    assert 0.0 <= got <= 1.0


# --- stick-slip --------------------------------------------------------------------------------------


def _sliding_record(n: int, vel_x: np.ndarray, force_x: np.ndarray, ref_speed: float = 0.1) -> EpisodeRecord:
    ref_vel = np.tile([-ref_speed, 0.0, 0.0], (n, 1))
    vel = np.zeros((n, 3))
    vel[:, 0] = vel_x
    force = np.zeros((n, 3))
    force[:, 0] = force_x
    force[:, 2] = 15.0
    return make_record(n, vel=vel, ref_vel=ref_vel, force_true=force)


def test_smooth_sliding_shows_no_stick_slip() -> None:
    n = 3000
    t = np.arange(n) * DT
    rec = _sliding_record(n, np.full(n, -0.1), 6.0 + 0.5 * np.sin(2 * np.pi * 0.5 * t))  # slow friction drift
    v = compute_metrics(rec)
    assert v["stick_slip_x"] < 0.02
    assert v["stick_events_x"] == 0


def test_sawtooth_stick_slip_is_detected_with_known_intensity_and_count() -> None:
    # 10 Hz cycles of 100 ticks: 80 ticks stuck (force builds 2 -> 10 N), 20 ticks slipping at 5x speed.
    n, period, stuck = 3000, 100, 80
    k = np.arange(n) % period
    vel_x = np.where(k < stuck, 0.0, -0.5)
    force_x = np.where(k < stuck, 2.0 + 8.0 * k / stuck, 10.0 - 8.0 * (k - stuck) / (period - stuck))
    v = compute_metrics(_sliding_record(n, vel_x, force_x))
    # A triangular wave of peak-to-peak 8 N has RMS 8 / (2 sqrt 3) about its mean.
    assert_close(v["stick_slip_x"], 8.0 / (2.0 * math.sqrt(3.0)), rtol=0.03, what="intensity")
    assert v["stick_events_x"] == n // period  # each cycle: stick, then slip


def test_stick_slip_ignores_free_phases_and_reference_stops() -> None:
    n, period = 2000, 100
    k = np.arange(n) % period
    vel_x, force_x = np.where(k < 80, 0.0, -0.5), np.where(k < 80, 2.0 + 0.1 * k, 0.0)
    rec = _sliding_record(n, vel_x, force_x)
    free = make_record(n, **{**_fields(rec), "phase": np.ones(n, dtype=np.int64)})
    v = compute_metrics(free)
    assert math.isnan(v["stick_slip_x"]) and v["stick_events_x"] == 0
    stopped = make_record(n, **{**_fields(rec), "ref_vel": np.zeros((n, 3))})
    assert compute_metrics(stopped)["stick_events_x"] == 0


def _fields(rec: EpisodeRecord) -> dict:
    return {k: getattr(rec, k) for k in ARRAY_FIELDS}


def test_stick_events_hysteresis_does_not_count_chatter_around_one_threshold() -> None:
    ref = np.full(100, -0.1)
    chatter = np.where(np.arange(100) % 2 == 0, -0.019, -0.021)  # r = 0.19 / 0.21: never above 0.5
    assert stick_events(chatter, ref, np.ones(100, dtype=bool)) == 0
    assert math.isnan(stick_slip_intensity(np.zeros(50), np.ones(50, dtype=bool), DT))


def test_runs_finds_maximal_true_runs() -> None:
    assert runs(np.array([1, 1, 0, 1, 0, 0, 1, 1, 1], dtype=bool)) == [(0, 2), (3, 4), (6, 9)]
    assert runs(np.zeros(0, dtype=bool)) == []


# --- energy, stiffness, counters ------------------------------------------------------------------


def test_tank_energy_and_stiffness_statistics() -> None:
    n = 1000
    tank = np.linspace(0.5, 1.5, n)
    tank[100:110] = 0.3
    k = np.tile([200.0, 400.0, 1000.0], (n, 1))
    k[:500, 2] = 600.0
    sat = np.zeros(n, dtype=bool)
    sat[5:8] = True
    v = compute_metrics(make_record(n, tank_energy=tank, stiffness=k, torque_saturated=sat, tank_eps=0.4))
    assert v["tank_min"] == 0.3 and v["tank_final"] == 1.5 and v["tank_below_eps_steps"] == 10
    assert (v["mean_k_x"], v["mean_k_y"], v["mean_k_z"]) == (200.0, 400.0, 800.0)
    assert v["torque_saturation_steps"] == 3
    assert v["steps"] == n


def test_energy_exchanged_integrates_force_dot_velocity() -> None:
    n = 1000  # 1 s: 10 N along z at 0.1 m/s is 1 J; an orthogonal force does no work
    f = np.tile([5.0, 0.0, 10.0], (n, 1))
    vel = np.tile([0.0, 0.3, 0.1], (n, 1))
    assert_close(compute_metrics(make_record(n, force_true=f, vel=vel))["energy_exchanged"], 1.0, rtol=1e-12, what="W")


def test_empty_record_gives_undefined_values_not_errors() -> None:
    v = compute_metrics(make_record(0, duration=1.0))
    assert v["steps"] == 0 and v["completed_fraction"] == 0.0
    assert math.isnan(v["pos_rmse"]) and math.isnan(v["peak_force"]) and math.isnan(v["tank_min"])


def test_window_metrics_restrict_to_each_disturbance_window() -> None:
    n = 1000
    f = np.tile([0.0, 0.0, 10.0], (n, 1))
    f[200:300, 2] = 40.0
    windows = ({"name": "lift", "t0": 0.2, "t1": 0.3}, {"name": "late", "t0": 5.0, "t1": 6.0})
    out = window_metrics(
        make_record(n, force_true=f, ref_force=np.tile([0, 0, 10.0], (n, 1)), disturbance_windows=windows)
    )
    assert out[0]["name"] == "lift" and out[0]["ticks"] == 100
    assert_close(out[0]["force_rmse_z"], 30.0, rtol=1e-9, what="window rmse")
    assert out[0]["peak_force"] == 40.0
    assert out[1]["ticks"] == 0 and math.isnan(out[1]["force_rmse_z"])
