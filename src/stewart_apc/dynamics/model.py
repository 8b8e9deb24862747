"""The interface every dynamics model implements (docs/architecture.md, "The one contract")."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from stewart_apc.arrays import FloatArray
from stewart_apc.dynamics.affine import AffineForces
from stewart_apc.model.description import Platform


@runtime_checkable
class DynamicsModel(Protocol):
    """Leg forces of legs 1-6 as ``a + B f_r`` (Eq. 15) for a platform state and an
    external wrench.

    ``pose``, ``twist`` (``v, omega`` of o in O), ``accel`` (``a, alpha``) and ``wrench``
    (at the interaction point, in O) are ``(6,)`` for one state or ``(N, 6)`` for a batch;
    a ``(6,)`` row next to a batch serves every sample, and ``None`` is zero. The answer is
    always batched: ``a`` ``(N, 6)``, ``B`` ``(N, 6, m)`` (``N = 1`` for a single state).
    """

    name: str
    summary: str
    platform: Platform

    def affine(
        self,
        pose: FloatArray,
        twist: FloatArray | None = None,
        accel: FloatArray | None = None,
        wrench: FloatArray | None = None,
    ) -> AffineForces: ...
