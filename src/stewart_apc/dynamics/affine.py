"""The one contract every dynamics model answers: ``f_legs = a + B f_r`` (Eq. 15).

``a`` (N, 6) carries gravity, inertia (leg inertia included where the model has it) and the
external wrench; ``B`` (N, 6, m) is purely kinematic, ``-(J6^T)^-1 J_r^T``. Strategies only
ever see these two arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stewart_apc.arrays import FloatArray
from stewart_apc.dynamics.affine_kernel import split_affine_batch


@dataclass(frozen=True)
class AffineForces:
    """Leg forces of legs 1-6 as an affine function of the redundant preloads (Eq. 15)."""

    a: FloatArray
    B: FloatArray

    def leg_forces(self, preload: FloatArray) -> FloatArray:
        """``a + B f_r`` for preloads ``(m,)`` or ``(N, m)``; returns ``(N, 6)``."""
        f_r = np.asarray(preload, dtype=float)
        if f_r.ndim == 1:
            f_r = np.broadcast_to(f_r, (len(self.a), f_r.shape[0]))
        forces: FloatArray = self.a + (self.B @ f_r[..., None])[..., 0]
        return forces

    def __getitem__(self, index: int) -> AffineForces:
        """One sample of a batch, still batched (N = 1)."""
        return AffineForces(a=self.a[index : index + 1], B=self.B[index : index + 1])

    def __len__(self) -> int:
        return len(self.a)


def affine_from_platform_wrench(
    jacobian: FloatArray, wrench: FloatArray, piston_axial: FloatArray | None = None
) -> AffineForces:
    r"""Split the platform's force balance into ``a + B f_r`` (Eqs. 12, 13, 15).

    ``jacobian`` (N, 6+m, 6) has rows ``[s_i, R b_i \times s_i]``; ``wrench`` (N, 6) is what the
    legs' axial forces must supply about o in O, :math:`J^T f_s = W`. With the piston terms
    ``p_i`` of Eq. 13 (N, 6+m), actuator forces are :math:`f_u = f_s + p`, so

    .. math::  f_{u,1..6} = J_6^{-T} (W + J_r^T p_r) + p_6 - J_6^{-T} J_r^T f_r ,

    computed by :func:`stewart_apc.dynamics.affine_kernel.split_affine`, the split the
    compiled models inline.
    """
    J = np.ascontiguousarray(jacobian, dtype=np.float64)
    W = np.ascontiguousarray(wrench, dtype=np.float64)
    if piston_axial is None:
        p = np.zeros(J.shape[:2])
    else:
        p = np.ascontiguousarray(piston_axial, dtype=np.float64)
    a, B = split_affine_batch(J, W, p)
    return AffineForces(a=a, B=B)
