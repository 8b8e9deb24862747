r"""The stiff environment the platform deforms (Section 4.2, Table 4).

A diagonal stiffness about the interaction point: the environment pushes back on the
platform with :math:`F = -K_t \delta p` and :math:`M = -K_r \delta\theta`, where
:math:`\delta p` is the interaction point's displacement from its home position and
:math:`\delta\theta` the rotation vector from the home orientation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stewart_apc.arrays import FloatArray
from stewart_apc.errors import InputError
from stewart_apc.model.description import Platform
from stewart_apc.model.pose import DEG, MM, rotation_matrix, rotation_vector


@dataclass(frozen=True)
class StiffEnvironment:
    """``stiffness`` (6,): N/m for x, y, z and N*m/rad for rx, ry, rz, about ``r_e``."""

    platform: Platform
    stiffness: FloatArray

    def __post_init__(self) -> None:
        k = np.asarray(self.stiffness, dtype=float)
        if k.shape != (6,) or not np.all(np.isfinite(k)) or np.any(k < 0):
            raise InputError("stiffness", k.tolist(), "expected 6 finite non-negative values")
        object.__setattr__(self, "stiffness", k)

    @classmethod
    def from_edge(cls, platform: Platform, stiffness: list[float]) -> StiffEnvironment:
        """Stiffness in N/mm (x, y, z) and N*m/deg (rx, ry, rz), as Table 4 states it."""
        k = np.asarray(stiffness, dtype=float)
        return cls(platform, np.concatenate([k[:3] / MM, k[3:] / DEG]))

    def wrench(self, pose: FloatArray) -> FloatArray:
        """``(N, 6)`` wrench on the platform at the interaction point, in O."""
        p = self.platform
        R = rotation_matrix(pose[:, 3:])
        R0 = rotation_matrix(p.home[3:])
        dp = pose[:, :3] + R @ p.interaction_point - (p.home[:3] + R0 @ p.interaction_point)
        dtheta = rotation_vector(R @ R0.T)
        return -np.concatenate([dp, dtheta], axis=-1) * self.stiffness
