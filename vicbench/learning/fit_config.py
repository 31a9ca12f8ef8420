"""Options of the GMM fit (EM, number of components by BIC), as a frozen dataclass."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Final

from vicbench.errors import ConfigError
from vicbench.learning.alignment import ALIGNMENT_METHODS, AlignmentMethod
from vicbench.validation import declared, validate_fields

#: Initialisations accepted by :attr:`GMMFitConfig.init`: scikit-learn's, plus
#: ``"time"`` (K equal time slices of the data give the initial components).
INIT_METHODS: Final[tuple[str, ...]] = ("kmeans", "k-means++", "random", "random_from_data", "time")


@dataclass(frozen=True)
class GMMFitConfig:
    """How :func:`~vicbench.learning.gmm.fit_gmm` fits the GMM.

    Attributes:
        n_components: fixed number of components K; ``None`` selects K by the
            minimum BIC over ``k_min..k_max``.
        k_min: smallest K tried by BIC selection.
        k_max: largest K tried by BIC selection (inclusive).
        k_step: coarse step of the BIC search. K = k_min, k_min + k_step, ...
            (and k_max) are fitted first, then every K within ``k_step - 1``
            of the best coarse K; ``k_step = 1`` is the exhaustive search.
        fit_rate_hz: rate the aligned demonstrations are resampled to before
            fitting, Hz. The 1 kHz samples are strongly correlated; 20 Hz still
            gives ~20 samples per demo across the fastest feature of the
            cleaning task (a ~1 s lowering into contact), cuts the EM cost 50x,
            and keeps BIC (which assumes independent samples) from choosing
            ever more components. On the 6-stroke synthetic task the GMR error
            at a given K is the same at 20 and 50 Hz.
        alignment: ``"linear"`` or ``"dtw"`` (see :mod:`vicbench.learning.alignment`).
        dtw_rate_hz: coarse rate of the DTW path, Hz (only for ``"dtw"``).
        dtw_smoothing_s: moving-average width of the DTW warp, s (only for ``"dtw"``).
        seed: ``random_state`` of every EM run (same seed for every K); it only
            matters for the random and k-means initialisations.
        n_init: EM restarts per K (best log-likelihood kept); useful only with
            a random initialisation.
        max_iter: EM iteration cap per run.
        tol: EM convergence threshold on the per-sample log-likelihood gain.
        reg_covar: variance added to each covariance diagonal, in standardised
            units when ``standardize`` (so ``reg_covar * std_j**2`` in physical units).
        init: EM initialisation, one of :data:`INIT_METHODS`. The default
            ``"time"`` starts from K equal time slices, so every component is
            local in time, as GMR over time needs. scikit-learn's k-means
            clusters the 10-D points and groups, e.g., all strokes together;
            on the 6-stroke synthetic task it left a 110-140 mm RMS position
            error at K = 20..60, against 4-25 mm with ``"time"``.
        standardize: fit on z-scored columns (conditioning of EM), then map the
            model back to physical units.
        n_threads: BLAS/OpenMP threads during the fit, pinned so that the same
            input and seed give bit-identical arrays on any machine with the
            same library versions (one thread was also the fastest here: the
            matrices are 10 x 10).
    """

    n_components: int | None = declared(None, low=1)
    k_min: int = declared(4, low=1)
    k_max: int = declared(96, low=1)
    k_step: int = declared(4, low=1)
    fit_rate_hz: float = declared(20.0, low=0.0, high=1000.0, low_inclusive=False)
    alignment: AlignmentMethod = "linear"
    dtw_rate_hz: float = declared(10.0, low=0.0, low_inclusive=False)
    dtw_smoothing_s: float = declared(0.5, low=0.0)
    seed: int = declared(0, low=0, high=2**32 - 1)
    n_init: int = declared(1, low=1)
    max_iter: int = declared(500, low=1)
    tol: float = declared(1e-3, low=0.0, low_inclusive=False)
    reg_covar: float = declared(1e-6, low=0.0, low_inclusive=False)
    init: str = "time"
    standardize: bool = True
    n_threads: int = declared(1, low=1)

    def __post_init__(self) -> None:
        if self.alignment not in ALIGNMENT_METHODS:
            raise ConfigError(
                f"alignment: unknown method {self.alignment!r}; expected one of {list(ALIGNMENT_METHODS)}"
            )
        if self.init not in INIT_METHODS:
            raise ConfigError(f"init: unknown initialisation {self.init!r}; expected one of {list(INIT_METHODS)}")
        validate_fields(self)
        if self.k_max < self.k_min:
            raise ConfigError(f"k_max: {self.k_max} must be >= k_min = {self.k_min}")

    @property
    def coarse_ks(self) -> tuple[int, ...]:
        """First pass of the K search: ``(n_components,)`` if fixed, else every
        ``k_step``-th K from ``k_min``, plus ``k_max``."""
        if self.n_components is not None:
            return (self.n_components,)
        ks = list(range(self.k_min, self.k_max + 1, self.k_step))
        if ks[-1] != self.k_max:
            ks.append(self.k_max)
        return tuple(ks)

    def refine_ks(self, best: int) -> tuple[int, ...]:
        """Second pass around the best coarse K: ``best +- (k_step - 1)`` within the range."""
        if self.n_components is not None:
            return ()
        low, high = max(self.k_min, best - self.k_step + 1), min(self.k_max, best + self.k_step - 1)
        return tuple(k for k in range(low, high + 1) if k not in self.coarse_ks)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict of every field (JSON-serialisable)."""
        return dataclasses.asdict(self)
