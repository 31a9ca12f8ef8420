"""Double-diagonalisation damping, compiled (oracle: :func:`vicbench.control.damping.double_diagonalization_damping`).

``D = 2 zeta K^1/2 C^-1/2 K^1/2`` with ``C = K^1/2 Lambda^-1 K^1/2``; ``C^-1/2``
from a Jacobi eigendecomposition of the 6 x 6 matrix.
"""

from __future__ import annotations

import math

import numpy as np

from vicbench.kernels.jit import kernel
from vicbench.kernels.linalg import symmetric_eigen
from vicbench.kernels.scratch import empty1, empty2

MAX_SIZE = 6
"""The largest stiffness (m, m) :func:`double_diagonalization` takes: a Cartesian wrench's six axes."""


@kernel
def double_diagonalization(lambda_inv: np.ndarray, k: np.ndarray, zeta: float, d: np.ndarray) -> bool:
    """Write the (m, m) damping for inverse Cartesian inertia ``lambda_inv`` and stiffness ``k`` into ``d``.

    Returns False (``d`` untouched) when ``C`` is not positive definite.
    """
    m = k.shape[0]
    if m > MAX_SIZE:
        raise ValueError("double_diagonalization: at most 6 x 6 (MAX_SIZE)")
    # scratch on the stack, the leading m x m block used
    s = empty1(MAX_SIZE)
    for i in range(m):
        s[i] = math.sqrt(k[i])
    c = empty2(MAX_SIZE, MAX_SIZE)
    for i in range(m):
        for j in range(m):
            c[i, j] = lambda_inv[i, j] * (s[i] * s[j])
    w = empty1(MAX_SIZE)
    v = empty2(MAX_SIZE, MAX_SIZE)
    work = empty2(MAX_SIZE, MAX_SIZE)
    if m == MAX_SIZE:  # the tick's case: the size as a literal, so the compiled loops know their bounds
        symmetric_eigen(c, MAX_SIZE, w, v, work)
    else:
        symmetric_eigen(c, m, w, v, work)
    for i in range(m):
        if not w[i] > 0.0:
            return False
        w[i] = 1.0 / math.sqrt(w[i])
    two_zeta = 2.0 * zeta
    for i in range(m):
        for j in range(i, m):
            acc = 0.0
            for p in range(m):
                acc += v[i, p] * w[p] * v[j, p]
            val = (two_zeta * (s[i] * s[j])) * acc
            d[i, j] = val
            d[j, i] = val
    return True
