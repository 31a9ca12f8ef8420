"""Kinesthetic teaching: admittance interface, momentum observer, the simulated teacher's demonstrations."""

from __future__ import annotations

import numpy as np
import pytest

from vicbench.cleaning_task import CleaningTask
from vicbench.closed_loop import ClosedLoop
from vicbench.control.modes import MotionMode
from vicbench.control.momentum_observer import MomentumObserver
from vicbench.envs.reference import default_reference_path
from vicbench.errors import ConfigError
from vicbench.learning import GMR, AdmittanceLevel, align_demos, learn_from_directory, load_demo_set, load_model
from vicbench.teaching import (
    ADMITTANCE_LEVELS,
    AdmittanceInterface,
    InterfaceButtons,
    TeachingConfig,
    record_demonstration,
    teach,
)


def test_admittance_levels_are_the_papers():
    assert [(g.mass, g.damping) for g in ADMITTANCE_LEVELS.values()] == [(6.0, 40.0), (4.0, 30.0), (2.0, 20.0)]


@pytest.mark.parametrize("level", list(AdmittanceLevel))
def test_admittance_reaches_terminal_velocity_f_over_d(level):
    adm = AdmittanceInterface(0.001)
    adm.reset(np.zeros(3), np.eye(3), InterfaceButtons(level=level))
    force = np.array([4.0, -2.0, 1.0, 0, 0, 0])
    for _ in range(5000):
        adm.step(force)
    gains = ADMITTANCE_LEVELS[level]
    np.testing.assert_allclose(adm.xd_d, force[:3] / gains.damping, rtol=1e-6)
    # Position: integral of v(t) = F/D (1 - exp(-t D/M)) (semi-implicit Euler, to O(dt)).
    t, tau = 5.0, gains.mass / gains.damping
    np.testing.assert_allclose(adm.x_d, force[:3] / gains.damping * (t - tau * (1 - np.exp(-t / tau))), rtol=2e-3)


def test_admittance_buttons_disable_translations_and_enable_rotations():
    adm = AdmittanceInterface(0.001)
    adm.reset(np.ones(3), np.eye(3), InterfaceButtons(translations=False, rotations=True))
    for _ in range(1000):
        adm.step(np.array([5.0, 5.0, 5.0, 0.0, 0.0, 0.2]))
    np.testing.assert_array_equal(adm.x_d, np.ones(3))
    assert adm.rot_d[0, 1] < -0.05  # rotated about z
    adm.buttons = InterfaceButtons(translations=True, rotations=False)
    r = adm.rot_d.copy()
    adm.step(np.array([5.0, 0.0, 0.0, 0.0, 0.0, 0.2]))
    np.testing.assert_array_equal(adm.rot_d, r)
    assert adm.x_d[0] > 1.0


def test_momentum_observer_in_quasi_static_contact():
    """Pressing on the table and holding: F_ext_hat = MuJoCo's contact force (RMSE < 0.1 N over 1 s)."""
    loop = ClosedLoop()
    obs = MomentumObserver(loop.controller.terms.model)
    obs.reset(loop.plant.q, loop.plant.qd)
    x0, r0 = loop.tcp_pose()
    x_d = np.array([x0[0], x0[1], loop.plant.table_height - 0.05])
    errors = []
    for i in range(3000):
        out = loop.tick(x_d, r0, np.full(3, 500.0))
        f_hat = obs.update(loop.plant.q, loop.plant.qd, out.arm_torque, 0.001)
        if i >= 2000:
            errors.append(f_hat - loop.plant.contact_force())
    rmse = np.sqrt(np.mean(np.square(errors), axis=0))
    assert loop.plant.contact_force()[2] > 10
    assert np.all(rmse < 0.1), rmse
    with pytest.raises(ConfigError, match="gain"):
        MomentumObserver(loop.controller.terms.model, gain=0.0)


def test_momentum_observer_sees_an_external_push_in_free_space():
    loop = ClosedLoop()
    obs = MomentumObserver(loop.controller.terms.model)
    obs.reset(loop.plant.q, loop.plant.qd)
    x0, r0 = loop.tcp_pose()
    push = np.array([5.0, -3.0, 4.0])
    loop.plant.set_tcp_external_force(push)
    for _ in range(1500):
        out = loop.tick(x0, r0, np.full(3, 500.0))
        f_hat = obs.update(loop.plant.q, loop.plant.qd, out.arm_torque, 0.001)
    np.testing.assert_allclose(f_hat, push, atol=0.05)


@pytest.fixture(scope="module")
def demo():
    return record_demonstration(0)


def _runs(mask: np.ndarray, min_len: int) -> list[tuple[int, int]]:
    edges = np.flatnonzero(np.diff(np.r_[0, mask.astype(int), 0]))
    return [(a, b) for a, b in zip(edges[::2], edges[1::2], strict=True) if b - a >= min_len]


def test_demonstration_has_six_contact_strokes_and_five_free_returns(demo):
    fz = demo.f_contact[:, 2]
    strokes = _runs(fz > 3.0, 1000)  # >= 1 s of pressing
    returns = _runs(fz < 0.5, 1000)
    inner_returns = [r for r in returns if strokes[0][1] <= r[0] and r[1] <= strokes[-1][0]]
    assert len(strokes) == 6
    assert len(inner_returns) == 5
    press = np.concatenate([fz[a + 1000 : b - 200] for a, b in strokes])
    assert 10.0 < np.median(press) < 30.0  # a person pressing a sponge
    assert np.max(np.abs(demo.f_contact)) < 60.0
    # Each stroke runs top -> bottom (x decreases) and is shifted by ~ the tool width in y.
    ys = [np.median(demo.x_d[a:b, 1]) for a, b in strokes]
    assert np.allclose(np.diff(ys), -0.07, atol=0.015)
    for a, b in strokes:
        assert demo.x_d[a, 0] - demo.x_d[b - 1, 0] > 0.15


def test_teacher_uses_locomotion_to_shift_and_high_admittance(demo):
    assert set(np.unique(demo.mode)) == {int(MotionMode.MANIPULATION), int(MotionMode.LOCOMOTION)}
    assert np.all(demo.admittance_level == int(AdmittanceLevel.HIGH))
    loco = demo.mode == int(MotionMode.LOCOMOTION)
    assert np.all(demo.f_contact[loco, 2] < 1.0)  # never in contact while the base moves
    assert len(_runs(loco, 100)) == 5


def test_force_estimate_tracks_contact_force_over_the_demo(demo):
    """The momentum observer is a first-order filter of the true external force (gain K_O = 100 /s)."""
    gain = TeachingConfig().observer_gain * 1e-3
    filtered = np.zeros_like(demo.f_contact)
    for i in range(1, len(filtered)):
        filtered[i] = filtered[i - 1] + gain * (demo.f_contact[i] - filtered[i - 1])
    rmse = np.sqrt(np.mean((demo.f_ext_hat - filtered) ** 2, axis=0))
    # Whole demonstration, stick-slip included; the human's wrench is decoupled (subtracted).
    assert np.all(rmse < [1.0, 0.5, 1.0]), rmse
    # Against the raw force the error also holds the stick-slip content above the observer's bandwidth.
    raw = np.sqrt(np.mean((demo.f_ext_hat - demo.f_contact) ** 2, axis=0))
    assert np.all(raw < [2.5, 0.5, 1.5]), raw


def test_demonstrations_vary_like_a_persons():
    short = TeachingConfig(task=CleaningTask(n_strokes=2))
    a = record_demonstration(1, short)
    b = record_demonstration(2, short)
    assert a.metadata["teacher_draw"] != b.metadata["teacher_draw"]
    n = min(a.n_samples, b.n_samples)
    assert np.mean(np.abs(a.x_d[:n] - b.x_d[:n])) > 0.002  # different timing and path offsets
    pa = np.median(a.f_contact[a.f_contact[:, 2] > 3, 2])
    pb = np.median(b.f_contact[b.f_contact[:, 2] > 3, 2])
    assert abs(pa - pb) > 0.2  # a different pressing force


def test_teaching_in_processes_writes_the_same_files_as_in_one(tmp_path):
    """``teach(workers=2)`` records each demonstration in a worker process: the same arrays, bit for bit, as
    one process recording them in turn, and progress reports each demonstration once, when it is done."""
    short = TeachingConfig(task=CleaningTask(n_strokes=1), end_hold=0.2)
    reports: list[tuple[int, int, int, int]] = []
    one = teach(tmp_path / "one", 2, 5, short)
    two = teach(tmp_path / "two", 2, 5, short, progress=lambda *a: reports.append(a), workers=2)
    assert [p.name for p in one] == [p.name for p in two]
    for a, b in zip(one, two, strict=True):
        with np.load(a) as fa, np.load(b) as fb:
            assert sorted(fa.files) == sorted(fb.files)
            for name in fa.files:
                np.testing.assert_array_equal(fa[name], fb[name], err_msg=f"{a.name}: {name}")
        assert a.with_suffix(".json").read_text() == b.with_suffix(".json").read_text()
    assert sorted(r[0] for r in reports) == [0, 1] and all(r[1] == 2 and r[2] == r[3] > 0 for r in reports)
    with pytest.raises(ConfigError, match="workers"):
        teach(tmp_path / "bad", 2, 0, short, workers=0)


# What the regenerated model must reproduce is the reference it produces, not its parameters: on another CPU
# (BLAS kernels, thread counts) the demonstrations and the fit differ in their last bits, and EM turns
# those into relative differences of up to ~1e-5 in the GMM's parameters (issue 19) that cancel in GMR.
# The bound comes from the fit's measured sensitivity (experiments/teaching_sensitivity.py, --draws 4
# --rel 1e-12 1e-9, docs/benchmark.md "What is reproducible"): the reference moves linearly with a
# relative perturbation r of every demonstration signal, by at most S r with S = 54 m (x_d), 66 m/s
# (xd_d), 1.9e4 N (F_d) and 1.6e4 N (its std) over 4 draws at each size (the same S at 1e-12 and 1e-9).
# A fresh regeneration on the machine that measured it moves it as r ~ 4e-12 would. The bound allows
# r = 1e-9 (a floating-point difference of the 60 s closed-loop simulations 250 times that one, 10^7
# times double precision):
REFERENCE_BOUND = {"x_d": 5.4e-8, "xd_d": 6.6e-8, "f_d": 1.9e-5, "f_std": 1.6e-5}
"""Largest difference allowed between the regenerated and the shipped reference on the 1 kHz grid (m, m/s, N, N)."""


@pytest.mark.slow
def test_regeneration_reproduces_the_shipped_reference(tmp_path):
    """``vicbench teach`` + ``vicbench learn`` with the default seeds give the reference that ships."""
    from vicbench.envs.params import TableCleaningParams
    from vicbench.envs.reference import phase_windows
    from vicbench.learning import ReferenceTrajectory

    teach(tmp_path / "demos", 3, 0)
    result = learn_from_directory(tmp_path / "demos", tmp_path / "model.npz")
    shipped = load_model(default_reference_path())
    fresh_ref = ReferenceTrajectory.from_model(result.model, rate_hz=1000.0, t_start=0.0)
    shipped_ref = ReferenceTrajectory.from_model(shipped, rate_hz=1000.0, t_start=0.0)
    assert fresh_ref.n_samples == shipped_ref.n_samples, "the same task length on the 1 kHz grid"
    for name, fresh, ship in (
        ("x_d", fresh_ref.x_d, shipped_ref.x_d),
        ("xd_d", fresh_ref.xd_d, shipped_ref.xd_d),
        ("f_d", fresh_ref.f_d, shipped_ref.f_d),
        ("f_std", fresh_ref.std[:, 6:9], shipped_ref.std[:, 6:9]),
    ):
        worst = float(np.max(np.abs(fresh - ship)))
        assert worst <= REFERENCE_BOUND[name], f"{name}: the regenerated reference differs by {worst:.3g}"
    threshold = TableCleaningParams().contact_threshold
    windows = [phase_windows(r.times, r.f_d[:, 2], threshold) for r in (fresh_ref, shipped_ref)]
    assert len(windows[0]) == len(windows[1])
    np.testing.assert_allclose(windows[0], windows[1], atol=1.0e-3 + 1e-9)  # a crossing may move by one tick

    # The learned reference reproduces the real demonstrations' mean within their spread.
    demos = load_demo_set(tmp_path / "demos")
    aligned = align_demos(demos, method="linear", rate_hz=100.0)
    ref = GMR(result.model)(aligned.t, with_covariance=False)
    for name, demo_values, learned, tol in (
        ("position", aligned.x_d, ref.x_d, 0.005),
        ("force", aligned.f_ext_hat, ref.f_d, 1.5),
    ):
        mean, spread = demo_values.mean(axis=0), demo_values.std(axis=0)
        inside = np.abs(learned - mean) <= 2.0 * spread + tol
        assert inside.mean() > 0.95, f"{name}: only {inside.mean():.1%} of samples within the demos' spread"
    free = aligned.f_ext_hat[:, :, 2].max(axis=0) < 0.5
    assert free.sum() > 1000
    # GMR over time smooths each touch-down and lift-off over a few tenths of a second: away from them (0.3 s
    # from any demonstration's contact) the learned force is near zero; next to them it leaks (measured with
    # the default seeds on the face contact with the plastic touch-down, K = 64: 95th percentile over all free
    # samples 1.04 N, every free sample above 1 N within 0.22 s of a contact; K = 52 on the inertial touch-down:
    # 1.33 N, within 0.14 s)
    contact = np.flatnonzero(~free)
    samples = np.flatnonzero(free)
    away = samples[np.min(np.abs(samples[:, None] - contact[None, :]), axis=1) > 30]  # 100 Hz
    assert away.size > 800
    assert np.abs(ref.f_d[away, 2]).max() < 1.0, "the learned force is near zero in free motion"
    assert np.percentile(np.abs(ref.f_d[free, 2]), 95) < 2.0, "and leaks little next to the transitions"
