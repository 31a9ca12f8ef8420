"""GMR against independent oracles: closed-form Gaussian conditioning, quadrature, the reference grid."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import assert_close
from scipy.stats import multivariate_normal

from vicbench.errors import ConfigError
from vicbench.learning import GMR, GMMModel, ReferenceTrajectory, gmr
from vicbench.learning.columns import COLUMNS

D = len(COLUMNS)


def random_spd(rng: np.random.Generator, dim: int, scale: float = 1.0) -> np.ndarray:
    """A well-conditioned random SPD matrix (eigenvalues in [0.2, 2] * scale)."""
    q, _ = np.linalg.qr(rng.normal(size=(dim, dim)))
    return scale * (q * rng.uniform(0.2, 2.0, dim)) @ q.T


def one_component(seed: int = 0) -> tuple[GMMModel, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    mu = rng.normal(size=D)
    sigma = random_spd(rng, D)
    sigma = 0.5 * (sigma + sigma.T)
    return GMMModel(priors=np.ones(1), means=mu[None], covariances=sigma[None]), mu, sigma


def test_single_component_equals_closed_form_conditional() -> None:
    model, mu, sigma = one_component()
    t = np.array([-2.0, -0.3, 0.0, 0.7, 3.5])
    result = gmr(model, t)
    # Closed form, written independently: inputs I = {0}, outputs O = {1..9}, via a linear solve.
    i, o = [0], list(range(1, D))
    s_ii, s_oi, s_oo = sigma[np.ix_(i, i)], sigma[np.ix_(o, i)], sigma[np.ix_(o, o)]
    expected_mean = mu[o][None, :] + np.linalg.solve(s_ii, (t[None, :] - mu[i][:, None])).T @ s_oi.T
    expected_cov = s_oo - s_oi @ np.linalg.solve(s_ii, s_oi.T)
    # Both sides are a handful of float64 operations on O(1) numbers: 1e-12 is rounding only.
    assert_close(result.mean, expected_mean, rtol=1e-12, what="conditional mean")
    assert result.covariance is not None
    for k in range(t.shape[0]):
        assert_close(result.covariance[k], expected_cov, rtol=1e-12, what="conditional covariance")


def two_components() -> GMMModel:
    rng = np.random.default_rng(7)
    means = rng.normal(size=(2, D))
    means[:, 0] = [0.0, 1.5]  # overlapping in t, so both responsibilities matter
    covs = np.stack([random_spd(rng, D, 0.5), random_spd(rng, D, 0.5)])
    covs = 0.5 * (covs + np.swapaxes(covs, 1, 2))
    return GMMModel(priors=np.array([0.35, 0.65]), means=means, covariances=covs)


def quadrature_moments(model: GMMModel, t: float, j: int) -> tuple[float, float]:
    """E[o_j | t] and Var[o_j | t] by trapezoidal quadrature of the mixture density p(t, o_j)."""
    idx = [0, j]
    centre = model.means[:, j]
    width = 12.0 * np.sqrt(model.covariances[:, j, j].max())
    grid = np.linspace(centre.min() - width, centre.max() + width, 20001)
    pts = np.column_stack([np.full_like(grid, t), grid])
    density = sum(
        p * multivariate_normal(mean=m[idx], cov=c[np.ix_(idx, idx)]).pdf(pts)
        for p, m, c in zip(model.priors, model.means, model.covariances, strict=True)
    )
    z = np.trapezoid(density, grid)
    mean = np.trapezoid(grid * density, grid) / z
    var = np.trapezoid((grid - mean) ** 2 * density, grid) / z
    return float(mean), float(var)


@pytest.mark.parametrize("t", [-1.0, 0.4, 0.75, 1.2, 3.0])
def test_two_components_match_quadrature_of_the_mixture_density(t: float) -> None:
    model = two_components()
    result = gmr(model, t)
    assert result.covariance is not None
    for j in range(1, D):
        mean, var = quadrature_moments(model, t, j)
        # 20001-point trapezoid over +-12 sigma of a smooth density: error << 1e-8.
        assert result.mean[0, j - 1] == pytest.approx(mean, rel=1e-8, abs=1e-9)
        assert result.covariance[0, j - 1, j - 1] == pytest.approx(var, rel=1e-7, abs=1e-9)


def test_two_components_cross_covariance_by_2d_quadrature() -> None:
    model = two_components()
    t, a, b = 0.6, 1, 8  # x and fz
    idx = [0, a, b]
    ga = np.linspace(-8, 8, 801)
    gb = np.linspace(-8, 8, 801)
    A, B = np.meshgrid(ga, gb, indexing="ij")
    pts = np.column_stack([np.full(A.size, t), A.ravel(), B.ravel()])
    density = sum(
        p * multivariate_normal(mean=m[idx], cov=c[np.ix_(idx, idx)]).pdf(pts)
        for p, m, c in zip(model.priors, model.means, model.covariances, strict=True)
    ).reshape(A.shape)
    z = np.trapezoid(np.trapezoid(density, gb, axis=1), ga)
    ma = np.trapezoid(np.trapezoid(A * density, gb, axis=1), ga) / z
    mb = np.trapezoid(np.trapezoid(B * density, gb, axis=1), ga) / z
    cab = np.trapezoid(np.trapezoid((A - ma) * (B - mb) * density, gb, axis=1), ga) / z
    result = gmr(model, t)
    assert result.covariance is not None
    # 801^2 grid with step 0.02 on unit-scale Gaussians: quadrature error ~1e-6.
    assert result.covariance[0, a - 1, b - 1] == pytest.approx(cab, abs=1e-5)
    assert result.mean[0, a - 1] == pytest.approx(ma, abs=1e-6)


def test_batched_equals_one_by_one_and_is_blocked_consistently() -> None:
    model = two_components()
    t = np.linspace(-3.0, 4.0, 50)
    conditioner = GMR(model)
    batched = conditioner(t)
    conditioner.block_size = 7  # exercise the block loop
    blocked = conditioner(t)
    assert batched.covariance is not None and blocked.covariance is not None
    assert_close(blocked.mean, batched.mean, rtol=1e-14, what="blocked mean")
    assert_close(blocked.covariance, batched.covariance, rtol=1e-13, what="blocked covariance")
    for k, tk in enumerate(t):
        single = conditioner(tk)
        assert single.covariance is not None
        assert_close(single.mean[0], batched.mean[k], rtol=1e-14, what="single mean")
        assert_close(single.covariance[0], batched.covariance[k], rtol=1e-13, what="single covariance")
    mean_only = conditioner(t, with_covariance=False)
    assert mean_only.covariance is None
    np.testing.assert_array_equal(mean_only.mean, blocked.mean)


def test_far_outside_the_data_stays_finite_and_follows_the_nearest_component() -> None:
    model = two_components()
    conditioner = GMR(model)
    h = conditioner.responsibilities([-1e6, 1e6])
    assert np.all(np.isfinite(h))
    assert_close(h.sum(axis=1), np.ones(2), rtol=1e-15, what="sum of responsibilities")
    result = conditioner(np.array([-1e6, 1e6]))
    assert np.all(np.isfinite(result.mean))
    assert result.covariance is not None and np.all(np.isfinite(result.covariance))
    # Far away, the component with the widest time variance dominates (log-densities, not pdfs underflowing).
    wide = int(np.argmax(model.covariances[:, 0, 0]))
    assert h[0, wide] == pytest.approx(1.0)


def test_covariance_is_symmetric_positive_definite() -> None:
    result = gmr(two_components(), np.linspace(-2, 3, 40))
    assert result.covariance is not None
    assert_close(result.covariance, np.swapaxes(result.covariance, 1, 2), rtol=1e-12, what="symmetry")
    assert np.all(np.linalg.eigvalsh(result.covariance) > 0)


def test_result_views_split_position_velocity_force() -> None:
    result = gmr(two_components(), [0.0, 1.0])
    np.testing.assert_array_equal(result.x_d, result.mean[:, 0:3])
    np.testing.assert_array_equal(result.xd_d, result.mean[:, 3:6])
    np.testing.assert_array_equal(result.f_d, result.mean[:, 6:9])


def test_bad_query_times_raise() -> None:
    with pytest.raises(ConfigError, match="t: query times must be finite"):
        gmr(two_components(), [0.0, np.nan])
    with pytest.raises(ConfigError, match=r"t: expected a scalar or a \(T,\) array"):
        gmr(two_components(), np.zeros((2, 2)))


def test_reference_grid_equals_gmr_and_clamps_beyond_the_ends() -> None:
    model = two_components()
    ref = ReferenceTrajectory.from_model(model, rate_hz=1000.0, t_start=0.0, t_end=0.5)
    assert ref.n_samples == 501
    assert ref.t_end == pytest.approx(0.5)
    direct = gmr(model, ref.times)
    assert ref.covariance is not None and direct.covariance is not None
    np.testing.assert_array_equal(ref.mean, direct.mean)
    np.testing.assert_array_equal(ref.covariance, direct.covariance)
    sample = ref.at(0.2504)  # nearest tick 250
    np.testing.assert_array_equal(sample.x_d, direct.mean[250, 0:3])
    np.testing.assert_array_equal(sample.xd_d, direct.mean[250, 3:6])
    np.testing.assert_array_equal(sample.f_d, direct.mean[250, 6:9])
    np.testing.assert_array_equal(sample.covariance, direct.covariance[250])
    assert ref.index(-5.0) == 0 and ref.index(0.0) == 0
    assert ref.index(0.5) == 500 and ref.index(99.0) == 500
    np.testing.assert_array_equal(ref.at(99.0).f_d, direct.mean[-1, 6:9])
    np.testing.assert_array_equal(ref.indices([-1.0, 0.0011, 0.3, 7.0]), [0, 1, 300, 500])
    np.testing.assert_array_equal(ref.std, np.sqrt(np.diagonal(direct.covariance, axis1=1, axis2=2)))


def test_reference_arrays_are_read_only_and_without_covariance_when_asked() -> None:
    ref = ReferenceTrajectory.from_model(two_components(), t_start=0.0, t_end=0.01, with_covariance=False)
    assert ref.covariance is None and ref.at(0.005).covariance is None
    with pytest.raises(ValueError, match="read-only"):
        ref.at(0.0).x_d[0] = 1.0
    with pytest.raises(ConfigError, match="covariance"):
        _ = ref.std
    with pytest.raises(ConfigError, match="t: expected a finite time"):
        ref.at(float("nan"))


def test_reference_validates_its_arrays() -> None:
    with pytest.raises(ConfigError, match=r"mean: expected shape \(N, 9\)"):
        ReferenceTrajectory(t_start=0.0, rate_hz=1000.0, mean=np.zeros((4, 8)))
    with pytest.raises(ConfigError, match=r"covariance: expected shape \(4, 9, 9\)"):
        ReferenceTrajectory(t_start=0.0, rate_hz=1000.0, mean=np.zeros((4, 9)), covariance=np.zeros((3, 9, 9)))
    with pytest.raises(ConfigError, match="rate_hz"):
        ReferenceTrajectory(t_start=0.0, rate_hz=0.0, mean=np.zeros((4, 9)))
    with pytest.raises(ConfigError, match="t_end"):
        ReferenceTrajectory.from_model(two_components(), t_start=1.0, t_end=0.0)
