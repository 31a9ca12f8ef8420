"""Cartesian damping by double diagonalisation (Ott, 2008; the paper's [22]).

Given the Cartesian inertia Lambda and a diagonal stiffness K, find Q with
``Lambda = Q^T Q`` and ``K = Q^T K0 Q`` (K0 diagonal) and set
``D = 2 zeta Q^T K0^(1/2) Q``: every generalized mode of the mass-spring system
is damped with ratio zeta. In closed form, with ``C = K^(1/2) Lambda^-1 K^(1/2)``,

    D = 2 zeta K^(1/2) C^(-1/2) K^(1/2),

which needs one symmetric eigendecomposition of C and no inverse of Lambda
(the controller has Lambda^-1 at hand). For a scalar mass m and stiffness k
this is the familiar ``2 zeta sqrt(k m)``.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack


def double_diagonalization_damping(lambda_inv: np.ndarray, stiffness: np.ndarray, zeta: float) -> np.ndarray:
    """Damping matrix for inverse Cartesian inertia ``lambda_inv`` and diagonal ``stiffness``.

    Args:
        lambda_inv: (m, m) symmetric positive definite inverse Cartesian inertia.
        stiffness: (m,) positive diagonal of the stiffness matrix.
        zeta: damping ratio (0.707 in the paper).

    Returns:
        (m, m) symmetric positive definite damping matrix.
    """
    s = np.sqrt(stiffness)
    ss = s[:, None] * s[None, :]
    w, u, info = lapack.dsyev(lambda_inv * ss)
    if info != 0 or w[0] <= 0.0:
        raise np.linalg.LinAlgError(f"double diagonalisation: C is not positive definite (info={info}, w={w})")
    # C^(-1/2) = U diag(w^-1/2) U^T, scaled on both sides by K^(1/2).
    return ((2.0 * zeta) * ss) * ((u * (1.0 / np.sqrt(w))) @ u.T)
