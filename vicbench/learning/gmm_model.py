"""The learned model: a Gaussian mixture over ``[t, x_d, xd_d, F]`` in physical units."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Final

import numpy as np

from vicbench.errors import ConfigError
from vicbench.io_atomic import json_copy
from vicbench.learning.columns import COLUMNS, INPUT_INDEX

#: Allowed deviation of ``sum(priors)`` from 1.
PRIORS_SUM_ATOL: Final[float] = 1e-8
#: Allowed asymmetry of a covariance, relative to its largest diagonal entry.
SYMMETRY_RTOL: Final[float] = 1e-10
#: Longest time span a model may cover, s (the paper's task takes about 62 s): a reference of this
#: span on the 1 kHz grid costs about 0.2 GB to build, so a file cannot ask for an hour-long episode.
MAX_TIME_RANGE_S: Final[float] = 300.0


@dataclass(frozen=True, eq=False)
class GMMModel:
    """K-component Gaussian mixture over the columns :data:`~vicbench.learning.columns.COLUMNS`.

    .. math::

        p(\\xi) = \\sum_{k=1}^{K} \\pi_k\\, \\mathcal{N}(\\xi;\\, \\mu_k, \\Sigma_k)

    Attributes:
        priors: ``(K,)`` mixing weights pi_k, non-negative, summing to 1.
        means: ``(K, D)`` component means mu_k, physical units per column
            (s, m, m/s, N).
        covariances: ``(K, D, D)`` symmetric positive definite Sigma_k, products
            of the column units.
        columns: the D column names; must equal ``COLUMNS`` (t first).
        metadata: JSON-serialisable dict (fit report, alignment, sources, versions).

    The constructor copies the arrays, makes them read-only and raises
    :class:`ConfigError` naming the field when a check fails.
    """

    priors: np.ndarray
    means: np.ndarray
    covariances: np.ndarray
    columns: tuple[str, ...] = COLUMNS
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        priors, means, covariances = validate_gmm_arrays(self.priors, self.means, self.covariances, self.columns)
        for name, arr in (("priors", priors), ("means", means), ("covariances", covariances)):
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "columns", tuple(self.columns))
        object.__setattr__(self, "metadata", json_copy("metadata", self.metadata))
        if "time_range_s" in self.metadata:
            check_time_range(self.metadata["time_range_s"])

    @property
    def n_components(self) -> int:
        """Number of components K."""
        return int(self.priors.shape[0])

    @property
    def time_range(self) -> tuple[float, float]:
        """Time span the model was fitted on, s.

        Read from ``metadata["time_range_s"]`` (written by the fit); for a model
        without it, the span of the component time means.
        """
        span = self.metadata.get("time_range_s")
        if span is not None:
            return check_time_range(span)
        mu_t = self.means[:, INPUT_INDEX]
        return float(mu_t.min()), float(mu_t.max())


def check_time_range(span: Any) -> tuple[float, float]:
    """``metadata["time_range_s"]`` checked: two finite numbers ``[start, end]``, ``start <= end``, the span at
    most :data:`MAX_TIME_RANGE_S`; :class:`ConfigError` naming the field otherwise."""
    if (
        not isinstance(span, (list, tuple))
        or len(span) != 2
        or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in span)
    ):
        raise ConfigError(f"metadata.time_range_s: expected [start, end] in seconds (two numbers), got {span!r}")
    start, end = float(span[0]), float(span[1])
    if not (np.isfinite(start) and np.isfinite(end)) or end < start:
        raise ConfigError(f"metadata.time_range_s: expected finite start <= end, got {span!r}")
    if end - start > MAX_TIME_RANGE_S:
        raise ConfigError(
            f"metadata.time_range_s: spans {end - start:g} s, more than the {MAX_TIME_RANGE_S:g} s a model may cover"
        )
    return start, end


def validate_gmm_arrays(
    priors: Any, means: Any, covariances: Any, columns: Sequence[str]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Check a mixture's arrays and return float64 copies.

    Checks: ``columns == COLUMNS``; shapes ``(K,)``, ``(K, D)``, ``(K, D, D)``
    with ``K >= 1``; finiteness; priors >= 0 summing to 1 (within
    :data:`PRIORS_SUM_ATOL`); each covariance symmetric (within
    :data:`SYMMETRY_RTOL`) and positive definite (Cholesky succeeds). Raises
    :class:`ConfigError` naming the field.
    """
    if tuple(columns) != COLUMNS:
        raise ConfigError(f"columns: expected exactly {list(COLUMNS)}, got {list(columns)}")
    dim = len(COLUMNS)
    arrays = {}
    for name, value in (("priors", priors), ("means", means), ("covariances", covariances)):
        try:
            arr = np.array(value, dtype=np.float64, copy=True)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"{name}: cannot be converted to a float array ({exc})") from exc
        if not np.all(np.isfinite(arr)):
            raise ConfigError(f"{name}: values must be finite")
        arrays[name] = arr
    p, mu, sigma = arrays["priors"], arrays["means"], arrays["covariances"]
    if p.ndim != 1 or p.shape[0] < 1:
        raise ConfigError(f"priors: expected shape (K,) with K >= 1, got {p.shape}")
    k = p.shape[0]
    if mu.shape != (k, dim):
        raise ConfigError(f"means: expected shape ({k}, {dim}) (K from priors, D from columns), got {mu.shape}")
    if sigma.shape != (k, dim, dim):
        raise ConfigError(f"covariances: expected shape ({k}, {dim}, {dim}), got {sigma.shape}")
    if np.any(p < 0.0):
        raise ConfigError(f"priors: must be >= 0, got {p.tolist()}")
    if abs(float(p.sum()) - 1.0) > PRIORS_SUM_ATOL:
        raise ConfigError(f"priors: must sum to 1 (within {PRIORS_SUM_ATOL:g}), sum is {float(p.sum())!r}")
    for j in range(k):
        scale = float(np.max(np.abs(np.diag(sigma[j])))) or 1.0
        asym = float(np.max(np.abs(sigma[j] - sigma[j].T)))
        if asym > SYMMETRY_RTOL * scale:
            raise ConfigError(f"covariances: component {j} is not symmetric (max |S - S^T| = {asym:.3g})")
        try:
            np.linalg.cholesky(sigma[j])
        except np.linalg.LinAlgError as exc:
            raise ConfigError(f"covariances: component {j} is not positive definite (SPD)") from exc
    return p, mu, sigma
