"""Alignment, GMM fit with K by BIC, and the learned reference on synthetic demonstrations."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from helpers import assert_close

from vicbench.config_loading import from_mapping
from vicbench.errors import ConfigError
from vicbench.learning import (
    GMR,
    Demonstration,
    GMMFitConfig,
    LearnResult,
    SyntheticCleaningTask,
    align_demos,
    fit_gmm,
    fit_reference,
    learn_from_directory,
    learn_reference,
    load_model,
    save_demo_set,
    save_model,
    synthetic_cleaning_demos,
)
from vicbench.learning.alignment import dtw_path

# ---------------------------------------------------------------- alignment


def profile(s: np.ndarray) -> np.ndarray:
    """A known smooth 3-D path over phase s in [0, 1], m."""
    return 0.2 * np.stack([np.sin(2 * np.pi * s), np.cos(3 * np.pi * s), s**2], axis=1)


def profile_rate(s: np.ndarray) -> np.ndarray:
    """d profile / d s, m per unit phase."""
    return 0.2 * np.stack([2 * np.pi * np.cos(2 * np.pi * s), -3 * np.pi * np.sin(3 * np.pi * s), 2 * s], axis=1)


def timed_copy(
    duration: float,
    warp: Callable[[np.ndarray], np.ndarray] = lambda u: u,
    warp_rate: Callable[[np.ndarray], np.ndarray] = np.ones_like,
) -> Demonstration:
    """The profile executed in ``duration`` s, phase s = warp(t / duration); force = 10 N/m * position."""
    t = np.arange(round(duration * 1000) + 1) / 1000.0
    u = t / t[-1]
    x = profile(warp(u))
    xd = profile_rate(warp(u)) * (warp_rate(u) / t[-1])[:, None]
    zeros = np.zeros(t.shape[0], dtype=np.int8)
    return Demonstration(t, x, xd, 10.0 * x, np.zeros_like(x), zeros, zeros)


def test_linear_alignment_recovers_the_profile_of_stretched_copies() -> None:
    demos = [timed_copy(8.0), timed_copy(10.0), timed_copy(13.0)]
    aligned = align_demos(demos, method="linear", rate_hz=100.0)
    mean_duration = (8.0 + 10.0 + 13.0) / 3
    assert aligned.t[0] == 0.0 and aligned.t[-1] == pytest.approx(mean_duration)
    assert_close(aligned.durations, [8.0, 10.0, 13.0], rtol=1e-12, what="durations")
    s = aligned.t / aligned.t[-1]
    for i in range(3):
        # Interpolating a 1 kHz smooth path: error <~ (1 ms * 0.4 m/s)^2 / 0.2 m ~ 1e-6 m.
        assert_close(aligned.x_d[i], profile(s), rtol=0, atol=2e-6, what="aligned position")
        # Velocities rescaled by T_i / T_mean: every copy has the mean-duration velocity.
        assert_close(aligned.xd_d[i], profile_rate(s) / mean_duration, rtol=0, atol=2e-5, what="rescaled velocity")
        assert_close(aligned.f_ext_hat[i], 10.0 * profile(s), rtol=0, atol=2e-5, what="force, not rescaled")


def test_dtw_alignment_undoes_a_nonlinear_time_warp() -> None:
    a = 0.08  # the second copy runs ahead then behind: s = u + a sin(2 pi u)
    demos = [
        timed_copy(10.0),
        timed_copy(12.0, lambda u: u + a * np.sin(2 * np.pi * u), lambda u: 1 + 2 * np.pi * a * np.cos(2 * np.pi * u)),
        timed_copy(8.0),
    ]
    linear = align_demos(demos, method="linear", rate_hz=100.0)
    dtw = align_demos(demos, method="dtw", rate_hz=100.0)
    target = profile(dtw.t / dtw.t[-1])
    linear_err = np.abs(linear.x_d[1] - target).max()
    dtw_err = np.abs(dtw.x_d[1] - target).max()
    assert linear_err > 0.1  # the warp displaces the path by up to ~0.12 m
    assert dtw_err < 0.1 * linear_err  # measured: 0.12 m -> 0.009 m
    # The reference demo (duration closest to the mean) and the uniform copy are untouched by DTW.
    assert_close(dtw.x_d[0], target, rtol=0, atol=2e-6, what="reference demo")
    # Velocities stay consistent with the warped positions (chain rule through the warp).
    slope = np.gradient(dtw.x_d[1], dtw.t, axis=0)
    scale = np.abs(dtw.xd_d[1]).max()
    assert np.abs(dtw.xd_d[1] - slope)[5:-5].max() < 0.02 * scale


def test_dtw_path_on_a_known_repetition() -> None:
    ref = np.array([[0.0], [1.0], [2.0], [3.0]])
    query = np.array([[0.0], [1.0], [1.0], [2.0], [3.0]])
    ri, qi = dtw_path(ref, query)
    assert list(zip(ri.tolist(), qi.tolist(), strict=True)) == [(0, 0), (1, 1), (1, 2), (2, 3), (3, 4)]


def test_alignment_rejects_bad_options() -> None:
    demos = [timed_copy(1.0)]
    with pytest.raises(ConfigError, match=r"method: unknown alignment 'warp'; expected one of \['linear', 'dtw'\]"):
        align_demos(demos, method="warp")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="demos: expected at least one"):
        align_demos([])
    with pytest.raises(ConfigError, match="rate_hz"):
        align_demos(demos, rate_hz=0.0)


# ---------------------------------------------------------------- BIC on a known mixture


@pytest.mark.parametrize("init", ["time", "kmeans"])
def test_bic_selects_the_true_number_of_clusters(init: str) -> None:
    rng = np.random.default_rng(11)
    centres = rng.normal(scale=6.0, size=(3, 10))
    centres[:, 0] = [0.0, 10.0, 20.0]  # separated in time too
    data = np.concatenate([c + rng.normal(scale=0.5, size=(300, 10)) for c in centres])
    config = GMMFitConfig(k_min=1, k_max=7, k_step=1, init=init)
    model, report = fit_gmm(data, config)
    assert report.ks == (1, 2, 3, 4, 5, 6, 7)
    assert report.chosen_k == 3 == model.n_components
    assert int(np.argmin(report.bic)) == 2
    assert_close(np.sort(model.priors), [1 / 3] * 3, rtol=0, atol=1e-6, what="priors")
    assert_close(model.means[:, 0], [0.0, 10.0, 20.0], rtol=0, atol=0.1, what="time means, sorted")


def test_coarse_to_fine_search_refines_around_the_best_coarse_k() -> None:
    config = GMMFitConfig(k_min=2, k_max=20, k_step=6)
    assert config.coarse_ks == (2, 8, 14, 20)
    assert config.refine_ks(8) == (3, 4, 5, 6, 7, 9, 10, 11, 12, 13)
    assert config.refine_ks(20) == (15, 16, 17, 18, 19)
    assert GMMFitConfig(n_components=5).coarse_ks == (5,) and GMMFitConfig(n_components=5).refine_ks(5) == ()


def test_bic_is_reported_in_physical_units() -> None:
    """Rescaling a column by c changes the physical BIC by exactly -2 n log c and leaves the model equivalent."""
    rng = np.random.default_rng(3)
    data = rng.normal(size=(400, 10)) * np.linspace(0.5, 3.0, 10)
    config = GMMFitConfig(n_components=2)
    _, base = fit_gmm(data, config)
    scaled = data.copy()
    scaled[:, 7] *= 1000.0
    _, report = fit_gmm(scaled, config)
    assert report.bic[0] - base.bic[0] == pytest.approx(2 * 400 * np.log(1000.0), rel=1e-9)


# ---------------------------------------------------------------- the cleaning task


TASK = SyntheticCleaningTask(n_strokes=2)
CONFIG = GMMFitConfig(k_min=4, k_max=32, k_step=4)


@pytest.fixture(scope="module")
def fitted() -> tuple[tuple[Demonstration, ...], LearnResult]:
    demos = synthetic_cleaning_demos(3, task=TASK, seed=3)
    return demos, fit_reference(demos, CONFIG)


def test_reference_reproduces_the_demonstrations_within_their_spread(
    fitted: tuple[tuple[Demonstration, ...], LearnResult],
) -> None:
    demos, result = fitted
    aligned = align_demos(demos, rate_hz=100.0)
    ref = GMR(result.model)(aligned.t)
    assert ref.covariance is not None
    # Positions: the demos' mean within twice their spread (+ 2 mm), almost everywhere. The GMR
    # smooths the minimum-jerk corners, so a few % of samples near corners may fall outside.
    mean, spread = aligned.x_d.mean(axis=0), aligned.x_d.std(axis=0, ddof=1)
    within = np.abs(ref.x_d - mean) <= 2 * spread + 0.002
    assert within.mean() > 0.95, within.mean(axis=0)
    assert np.sqrt(np.mean((ref.x_d - mean) ** 2)) < 0.003  # m; measured 1.6 mm
    # Forces: likewise with a 0.5 N floor (sensor noise 0.5 N).
    f_mean, f_spread = aligned.f_ext_hat.mean(axis=0), aligned.f_ext_hat.std(axis=0, ddof=1)
    assert (np.abs(ref.f_d - f_mean) <= 2 * f_spread + 0.5).mean() > 0.9
    # The +-2 sigma GMR band holds the demonstrations (a Gaussian band would hold 95 %).
    std = np.sqrt(np.diagonal(ref.covariance, axis1=1, axis2=2))
    assert (np.abs(aligned.x_d - ref.x_d) <= 2 * std[:, 0:3]).mean() > 0.9
    assert (np.abs(aligned.f_ext_hat - ref.f_d) <= 2 * std[:, 6:9]).mean() > 0.9


def test_reference_force_is_about_20_n_in_contact_and_zero_in_free_motion(
    fitted: tuple[tuple[Demonstration, ...], LearnResult],
) -> None:
    demos, result = fitted
    aligned = align_demos(demos, rate_hz=100.0)
    ref = GMR(result.model)(aligned.t)
    nominal, _, _ = TASK.profile(aligned.t * TASK.duration / aligned.t[-1])
    z = nominal[:, 2]
    in_contact = z < TASK.surface_z
    # Free motion at least 0.5 s away from any contact (GMR smooths the 20 N steps over ~0.3 s).
    near_contact = np.convolve(in_contact.astype(float), np.ones(101), mode="same") > 0
    free = ~near_contact
    assert free.mean() > 0.2
    assert np.abs(ref.f_d[free]).max() < 1.0  # N
    # Mid-stroke: fully pressed, away from the stroke ends.
    mid = (z < TASK.surface_z - 0.9 * TASK.penetration) & (
        np.abs(nominal[:, 0] - TASK.start[0] - TASK.stroke_length / 2) < 0.1
    )
    assert mid.mean() > 0.1
    demo_level = aligned.f_ext_hat[:, mid, 2].mean()  # 500 N/m * (40 mm + per-demo offset)
    assert abs(demo_level - 20.0) < 2.0
    assert_close(ref.f_d[mid, 2], np.full(mid.sum(), demo_level), rtol=0, atol=1.0, what="F_z mid-stroke")
    # Friction opposes the +x stroke: F_x ~ -0.3 * F_z.
    assert_close(
        ref.f_d[mid, 0], np.full(mid.sum(), -TASK.friction * demo_level), rtol=0, atol=1.0, what="F_x friction"
    )


def test_fit_report_and_metadata(fitted: tuple[tuple[Demonstration, ...], LearnResult]) -> None:
    demos, result = fitted
    report, model = result.report, result.model
    assert report.chosen_k == model.n_components
    assert CONFIG.k_min <= report.chosen_k <= CONFIG.k_max
    assert report.chosen_k in report.ks and list(report.ks) == sorted(report.ks)
    assert len(report.bic) == len(report.ks) == len(report.converged) == len(report.n_iter)
    assert report.bic[report.ks.index(report.chosen_k)] == min(report.bic)
    assert report.fit_time_s > 0.0
    assert report.n_samples == 3 * (round(np.mean([d.duration for d in demos]) * CONFIG.fit_rate_hz) + 1)
    meta = model.metadata
    assert meta["fit"] == report.to_dict(include_time=False)
    assert meta["config"] == CONFIG.to_dict()
    assert meta["alignment"]["method"] == "linear"
    assert [s["content_sha256"] for s in meta["source_demos"]] == [d.content_hash() for d in demos]
    assert meta["time_range_s"][0] == 0.0
    assert meta["time_range_s"][1] == pytest.approx(np.mean([d.duration for d in demos]))
    assert model.time_range == tuple(meta["time_range_s"])
    assert set(meta["versions"]) == {"vicbench", "numpy", "scipy", "sklearn"}
    assert np.all(np.diff(model.means[:, 0]) >= 0)  # components sorted by time


def test_same_seed_gives_bit_identical_arrays_and_files(tmp_path: Path) -> None:
    demos = synthetic_cleaning_demos(3, task=TASK, seed=5)
    config = GMMFitConfig(k_min=6, k_max=12, k_step=3, init="kmeans", seed=123)
    a = learn_reference(demos, config)
    b = learn_reference(demos, config)
    for name in ("priors", "means", "covariances"):
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes(), name
    assert a.metadata == b.metadata
    save_model(a, tmp_path / "a.npz")
    save_model(b, tmp_path / "b.npz")
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()
    c = learn_reference(demos, GMMFitConfig(k_min=6, k_max=12, k_step=3, init="kmeans", seed=124))
    assert c.metadata["config"]["seed"] == 124  # the seed is recorded


def test_learn_from_directory_writes_the_model_and_reports_progress(tmp_path: Path) -> None:
    demos = synthetic_cleaning_demos(2, task=SyntheticCleaningTask(n_strokes=1), seed=9)
    save_demo_set(tmp_path / "demos", demos)
    events: list[tuple[str, int, int]] = []
    config = GMMFitConfig(k_min=2, k_max=8, k_step=3)
    result = learn_from_directory(
        tmp_path / "demos", tmp_path / "out" / "model.npz", config, progress=lambda *e: events.append(e)
    )
    loaded = load_model(tmp_path / "out" / "model.npz")
    np.testing.assert_array_equal(loaded.means, result.model.means)
    assert loaded.metadata == result.model.metadata
    assert events[:2] == [("load", 1, 2), ("load", 2, 2)]
    fit_events = [e for e in events if e[0] == "fit"]
    assert [e[1] for e in fit_events] == list(range(1, len(result.report.ks) + 1))
    assert fit_events[-1][2] == len(result.report.ks)


def test_fit_rejects_bad_data() -> None:
    with pytest.raises(ConfigError, match=r"data: expected shape \(n, 10\)"):
        fit_gmm(np.zeros((50, 9)))
    with pytest.raises(ConfigError, match="data: values must be finite"):
        fit_gmm(np.full((50, 10), np.nan), GMMFitConfig(n_components=2))
    with pytest.raises(ConfigError, match="data: 50 samples are too few for K = 96"):
        fit_gmm(np.random.default_rng(0).normal(size=(50, 10)))


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("n_components", 0, r"n_components: 0 is outside the allowed range \[1, inf\]"),
        ("k_min", 2.5, "k_min: expected an integer, got 2.5"),
        ("k_max", 2, "k_max: 2 must be >= k_min = 4"),
        ("k_step", 0, "k_step: 0 is outside"),
        ("fit_rate_hz", 0.0, "fit_rate_hz"),
        ("fit_rate_hz", 2000.0, "fit_rate_hz"),
        ("alignment", "none", r"alignment: unknown method 'none'; expected one of \['linear', 'dtw'\]"),
        ("seed", -1, "seed: -1 is outside"),
        ("n_init", True, "n_init: expected an integer, got True"),
        ("tol", 0.0, "tol"),
        ("reg_covar", -1e-6, "reg_covar"),
        ("init", "spectral", r"init: unknown initialisation 'spectral'; expected one of \['kmeans'"),
        ("standardize", 1, "standardize: expected a bool"),
        ("n_threads", 0, "n_threads"),
    ],
)
def test_config_rejects_bad_values_naming_the_field(field: str, value: object, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        GMMFitConfig(**{field: value})  # type: ignore[arg-type]


def test_config_round_trips_through_a_dict_and_rejects_unknown_keys() -> None:
    config = GMMFitConfig(k_min=3, k_max=9, alignment="dtw", seed=4)
    assert from_mapping(GMMFitConfig, config.to_dict()) == config
    with pytest.raises(ConfigError, match=r"GMMFitConfig: unknown key 'kmax'; valid keys: "):
        from_mapping(GMMFitConfig, {"kmax": 3})


def test_parallel_k_search_is_bit_for_bit_the_serial_one(
    fitted: tuple[tuple[Demonstration, ...], LearnResult],
) -> None:
    """Candidate K fitted in 2 worker processes: the same BIC, the same K, the same arrays, the same tracking."""
    demos, serial = fitted
    parallel = fit_reference(demos, CONFIG, workers=2)
    assert parallel.report.ks == serial.report.ks and parallel.report.bic == serial.report.bic
    for name in ("priors", "means", "covariances"):
        assert getattr(parallel.model, name).tobytes() == getattr(serial.model, name).tobytes(), name
    assert parallel.model.metadata == serial.model.metadata
    aligned = align_demos(demos, rate_hz=100.0)
    err = [np.sqrt(np.mean((GMR(r.model)(aligned.t).x_d - aligned.x_d.mean(axis=0)) ** 2)) for r in (serial, parallel)]
    assert err[0] == err[1] < 0.003  # m: the reference tracks the demonstrations exactly as well
    with pytest.raises(ConfigError, match="workers"):
        fit_reference(demos, CONFIG, workers=0)
