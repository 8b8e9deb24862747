r"""The split of the platform's force balance into ``a + B f_r`` (Eqs. 12, 13, 15), compiled.

Every model ends in the same linear algebra: the legs' axial forces balance a wrench,
:math:`J^T f_s = W`, and the actuator forces are :math:`f_u = f_s + p` with the piston
terms :math:`p` of Eq. 13. Solved for legs 1-6 with the redundant preloads as parameters,

.. math:: f_{u,1..6} = J_6^{-T} (W + J_r^T p_r) + p_6 - J_6^{-T} J_r^T f_r .

:func:`split_affine` is that split for one sample, inlined into the static and rigid
kernels; :func:`split_affine_batch` runs it over a batch for the numpy models
(:func:`stewart_apc.dynamics.affine.affine_from_platform_wrench`). A control tick is a
batch of one, where a compiled 6x6 solve costs less than numpy's or LAPACK's call overhead.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.linalg import LinAlgError

from stewart_apc.arrays import FloatArray


@njit(cache=True)
def split_affine_batch(
    jacobian: FloatArray, wrench: FloatArray, piston: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """:func:`split_affine` for ``jacobian`` (N, 6+m, 6), ``wrench`` (N, 6) and ``piston``
    (N, 6+m); returns ``a`` (N, 6) and ``B`` (N, 6, m)."""
    N, n = jacobian.shape[0], jacobian.shape[1]
    a = np.empty((N, 6))
    B = np.empty((N, 6, n - 6))
    A = np.empty((6, 6))
    X = np.empty((6, n - 5))
    for k in range(N):
        split_affine(jacobian[k], wrench[k], piston[k], A, X, a[k], B[k])
    return a, B


@njit(cache=True, inline="always")
def split_affine(
    J: FloatArray,
    W: FloatArray,
    piston: FloatArray,
    A: FloatArray,
    X: FloatArray,
    a: FloatArray,
    B: FloatArray,
) -> None:
    r"""Eqs. 12, 13, 15 for one sample: :math:`J^T f_s = W` with :math:`f_u = f_s + p`, so
    :math:`f_{u,1..6} = J_6^{-T} (W + J_r^T p_r) + p_6 - J_6^{-T} J_r^T f_r` into ``a`` (6,)
    and ``B`` (6, m). ``J`` (n, 6) has rows ``[s_i, R b_i x s_i]``; ``A`` (6, 6) and ``X``
    (6, 1 + m) are scratch.

    :implements: Eqs. 12, 13
    """
    n = J.shape[0]
    for i in range(6):
        X[i, 0] = W[i]
        for r in range(6, n):
            X[i, 0] += J[r, i] * piston[r]
            X[i, r - 5] = -J[r, i]
        for c in range(6):
            A[i, c] = J[c, i]
    _solve(A, X)
    for i in range(6):
        a[i] = X[i, 0] + piston[i]
        for r in range(n - 6):
            B[i, r] = X[i, r + 1]


@njit(cache=True, inline="always")
def _solve(A: FloatArray, X: FloatArray) -> None:
    """``X <- A^-1 X`` by Gaussian elimination with partial pivoting (what LAPACK's
    ``dgesv`` does); ``A`` is overwritten. Raises ``LinAlgError`` on an exactly singular
    ``A``, as ``np.linalg.solve`` does."""
    n, m = A.shape[0], X.shape[1]
    for c in range(n):
        p = c
        for r in range(c + 1, n):
            if abs(A[r, c]) > abs(A[p, c]):
                p = r
        if A[p, c] == 0.0:
            raise LinAlgError("Singular matrix")
        if p != c:
            for j in range(c, n):
                A[c, j], A[p, j] = A[p, j], A[c, j]
            for j in range(m):
                X[c, j], X[p, j] = X[p, j], X[c, j]
        for r in range(c + 1, n):
            f = A[r, c] / A[c, c]
            for j in range(c + 1, n):
                A[r, j] -= f * A[c, j]
            for j in range(m):
                X[r, j] -= f * X[c, j]
    for c in range(n - 1, -1, -1):
        for j in range(m):
            x = X[c, j]
            for r in range(c + 1, n):
                x -= A[c, r] * X[r, j]
            X[c, j] = x / A[c, c]
