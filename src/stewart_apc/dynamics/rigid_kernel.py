r"""The rigid model's kernels, compiled: the tree's generalised forces projected onto the
platform (:math:`G^T \tau`), and the projection less the external wrench split into
``a + B f_r`` (Eqs. 12, 15).

Loops over samples and legs compiled by numba, as in :mod:`stewart_apc.dynamics.static_kernel`;
the loop-closing tree state they read (``rows``, ``R``) is
:func:`stewart_apc.model.loop_closure_kernel.loop_closing_state`'s.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from stewart_apc.arrays import FloatArray, IntArray
from stewart_apc.dynamics.affine_kernel import split_affine
from stewart_apc.model.compiled_geometry import subtract_wrench_at_origin


@njit(cache=True)
def platform_wrench(
    rows: FloatArray,
    R: FloatArray,
    tau: FloatArray,
    leg_v: IntArray,
    force_v: IntArray,
    moment_v: IntArray,
) -> FloatArray:
    """``G^T tau`` (N, 6) for the tree's generalised forces ``tau`` (N, nv): see
    :func:`_platform_wrench`."""
    W = np.empty((tau.shape[0], 6))
    for k in range(tau.shape[0]):
        _platform_wrench(rows[k], R[k], tau[k], leg_v, force_v, moment_v, W[k])
    return W


@njit(cache=True)
def rigid_affine(
    rows: FloatArray,
    R: FloatArray,
    tau: FloatArray,
    leg_v: IntArray,
    force_v: IntArray,
    moment_v: IntArray,
    wrench: FloatArray,
    interaction_point: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    r""":math:`G^T \tau - X w = J^T u` split into ``a`` (N, 6) and ``B`` (N, 6, m) (Eqs. 12,
    15); the tree's forces carry the pistons' weight and inertia, so no axial term is left."""
    N, n = tau.shape[0], rows.shape[1]
    a = np.empty((N, 6))
    B = np.empty((N, 6, n - 6))
    W = np.empty(6)
    no_piston = np.zeros(n)
    A = np.empty((6, 6))
    X = np.empty((6, n - 5))
    for k in range(N):
        _platform_wrench(rows[k], R[k], tau[k], leg_v, force_v, moment_v, W)
        subtract_wrench_at_origin(R[k], interaction_point, wrench[k], W)
        split_affine(rows[k, :, 2, :], W, no_piston, A, X, a[k], B[k])
    return a, B


@njit(cache=True, inline="always")
def _platform_wrench(
    rows: FloatArray,
    R: FloatArray,
    tau: FloatArray,
    leg_v: IntArray,
    force_v: IntArray,
    moment_v: IntArray,
    W: FloatArray,
) -> None:
    """One sample's tree forces ``tau`` (nv,) as one wrench on the platform about o, in O:
    every leg joint's force reaches the platform along its row of G, and the free-flyer's
    local force and moment turn into O."""
    for j in range(6):
        total = 0.0
        for i in range(rows.shape[0]):
            for r in range(3):
                total += tau[leg_v[i, r]] * rows[i, r, j]
        W[j] = total
    for j in range(3):
        for c in range(3):
            W[j] += R[j, c] * tau[force_v[c]]
            W[3 + j] += R[j, c] * tau[moment_v[c]]
