"""Universal-joint frames of the legs: the convention shared by the URDF, the MJCF and
every dynamics model that resolves a leg's own rotation.

Leg i's base (universal) joint frame ``U_i`` sits at ``A_i`` with its z axis along the
home leg axis ``s_i0`` and its x axis the world axis least aligned with ``s_i0``, made
orthogonal. The first revolute turns about ``U_i``'s x axis (fixed in the base), the second
about the y axis of the first body, so the cylinder's rotation is
``U_i Rx(theta_1) Ry(theta_2)`` and the leg axis is its z column.
"""

from __future__ import annotations

import numpy as np

from stewart_apc.arrays import FloatArray


def universal_joint_frames(home_units: FloatArray) -> FloatArray:
    """``(n, 3, 3)`` rotations ``U_i`` (columns: x, y, z axes in O) from home units ``(n, 3)``."""
    z = np.asarray(home_units, dtype=float)
    z = z / np.linalg.norm(z, axis=-1, keepdims=True)
    ref = np.eye(3)[np.argmin(np.abs(z), axis=-1)]
    x = ref - np.einsum("ki,ki->k", ref, z)[:, None] * z
    x /= np.linalg.norm(x, axis=-1, keepdims=True)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=-1)
