"""The one contract every dynamics model answers: ``f_legs = a + B f_r`` (Eq. 15).

``a`` (N, 6) carries gravity, inertia (leg inertia included where the model has it) and the
external wrench; ``B`` (N, 6, m) is purely kinematic, ``-(J6^T)^-1 J_r^T``. Strategies only
ever see these two arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class AffineForces:
    """Leg forces of legs 1-6 as an affine function of the redundant preloads (Eq. 15)."""

    a: np.ndarray
    B: np.ndarray

    def leg_forces(self, preload: np.ndarray) -> np.ndarray:
        """``a + B f_r`` for preloads ``(m,)`` or ``(N, m)``; returns ``(N, 6)``."""
        f_r = np.asarray(preload, dtype=float)
        if f_r.ndim == 1:
            f_r = np.broadcast_to(f_r, (len(self.a), f_r.shape[0]))
        return self.a + np.einsum("nij,nj->ni", self.B, f_r)

    def __getitem__(self, index: int) -> AffineForces:
        """One sample of a batch, still batched (N = 1)."""
        return AffineForces(a=self.a[index : index + 1], B=self.B[index : index + 1])

    def __len__(self) -> int:
        return len(self.a)
