"""Poses at the edges (mm, degrees) and inside (m, rad, rotation matrices).

Edge convention (docs/architecture.md, "Conventions"): ``x y z`` in mm, ``rx ry rz`` in
degrees, ``R = Rz(rz) @ Ry(ry) @ Rx(rx)``. Every function is vectorised over a leading axis.
"""

from __future__ import annotations

import math
from typing import TypeVar

import numpy as np

from stewart_apc.arrays import FloatArray

MM = 1e-3
DEG = np.pi / 180.0


def rotation_matrix(angles: FloatArray) -> FloatArray:
    """``Rz(rz) Ry(ry) Rx(rx)`` for angles ``(..., 3)`` in rad; returns ``(..., 3, 3)``."""
    angles = np.asarray(angles, dtype=float)
    if angles.size == 3:
        # One pose per control tick: scalar trigonometry beats a dozen tiny array ops.
        rx, ry, rz = angles.ravel().tolist()
        one = rotation_rows(
            math.cos(rx), math.cos(ry), math.cos(rz), math.sin(rx), math.sin(ry), math.sin(rz)
        )
        return np.array(one).reshape(*angles.shape[:-1], 3, 3)
    x, y, z = angles[..., 0], angles[..., 1], angles[..., 2]
    rows = rotation_rows(np.cos(x), np.cos(y), np.cos(z), np.sin(x), np.sin(y), np.sin(z))
    R = np.empty((*angles.shape[:-1], 3, 3))
    for i, row in enumerate(rows):
        for j, entry in enumerate(row):
            R[..., i, j] = entry
    return R


def rotation_vector(R: FloatArray) -> FloatArray:
    """The rotation vector (unit axis times angle, rad) of rotation matrices ``(..., 3, 3)``,
    the logarithm on SO(3); returns ``(..., 3)``."""
    R = np.asarray(R, dtype=float)
    if R.size == 9:
        # One pose per simulator cycle: Pinocchio's log3 takes about 10 us where scipy's
        # Rotation takes 60 times longer, most of a 1 kHz simulated controller's cycle.
        import pinocchio as pin

        return np.asarray(pin.log3(R.reshape(3, 3))).reshape(*R.shape[:-2], 3)
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(R.reshape(-1, 3, 3)).as_rotvec().reshape(*R.shape[:-2], 3)


_Trig = TypeVar("_Trig", float, FloatArray)


def rotation_rows(
    cx: _Trig, cy: _Trig, cz: _Trig, sx: _Trig, sy: _Trig, sz: _Trig
) -> tuple[tuple[_Trig, _Trig, _Trig], tuple[_Trig, _Trig, _Trig], tuple[_Trig, _Trig, _Trig]]:
    """The rows of ``Rz(rz) Ry(ry) Rx(rx)`` from the cosines and sines of ``rx, ry, rz``.

    The one statement of the rotation: :func:`rotation_matrix` evaluates it on floats and
    on arrays, and :func:`stewart_apc.model.compiled_geometry.rotation` compiles it as is.
    """
    return (
        (cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx),
        (sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx),
        (-sy, cy * sx, cy * cx),
    )


def cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """``a x b`` over the last axis (broadcasting); several times faster than ``np.cross``
    on small arrays."""
    if a.size + b.size > _SMALL:
        # Batches: index gathers touch each element once per term, the outer product thrice.
        return a[..., _NEXT] * b[..., _PREV] - a[..., _PREV] * b[..., _NEXT]
    # One control tick: the outer product a b^T contracted with the Levi-Civita symbol is
    # two numpy calls where the gathers take seven. The symbol's entries are 0 and +-1, so
    # every component is a_j b_k - a_k b_j rounded once, as in the gathers.
    outer = a[..., :, None] * b[..., None, :]
    return outer.reshape(*outer.shape[:-2], 9) @ _LEVI_CIVITA


# Operand sizes up to which call overhead, not memory traffic, sets the cost.
_SMALL = 256
# Index arrays, not lists: numpy takes a faster path for them.
_NEXT = np.array([1, 2, 0])
_PREV = np.array([2, 0, 1])
# _LEVI_CIVITA[3 j + k, i] = epsilon_ijk
_LEVI_CIVITA = np.zeros((9, 3))
_LEVI_CIVITA[[5, 6, 1], [0, 1, 2]] = 1.0
_LEVI_CIVITA[[7, 2, 3], [0, 1, 2]] = -1.0


def dot(a: FloatArray, b: FloatArray) -> FloatArray:
    """``a . b`` over the last axis."""
    out: FloatArray = (a * b).sum(axis=-1)
    return out


def rotation_angles(R: FloatArray) -> FloatArray:
    """Inverse of :func:`rotation_matrix` (``|ry| < 90 deg``); returns ``(..., 3)`` in rad."""
    R = np.asarray(R, dtype=float)
    rx = np.arctan2(R[..., 2, 1], R[..., 2, 2])
    ry = np.arcsin(np.clip(-R[..., 2, 0], -1.0, 1.0))
    rz = np.arctan2(R[..., 1, 0], R[..., 0, 0])
    return np.stack([rx, ry, rz], axis=-1)


def pose_from_edge(pose_mm_deg: FloatArray) -> FloatArray:
    """``(..., 6)`` pose in mm/deg to SI ``(..., 6)`` pose in m/rad."""
    p = np.asarray(pose_mm_deg, dtype=float)
    return np.concatenate([p[..., :3] * MM, p[..., 3:] * DEG], axis=-1)


def pose_to_edge(pose: FloatArray) -> FloatArray:
    """SI ``(..., 6)`` pose to mm/deg."""
    p = np.asarray(pose, dtype=float)
    return np.concatenate([p[..., :3] / MM, p[..., 3:] / DEG], axis=-1)


def euler_rate_matrix(angles: FloatArray) -> FloatArray:
    """``E`` with ``omega = E(angles) @ angle_rates`` for ``R = Rz Ry Rx``."""
    angles = np.asarray(angles, dtype=float)
    ry, rz = angles[..., 1], angles[..., 2]
    cy, sy, cz, sz = np.cos(ry), np.sin(ry), np.cos(rz), np.sin(rz)
    E = np.zeros((*angles.shape[:-1], 3, 3))
    E[..., 0, 0], E[..., 1, 0], E[..., 2, 0] = cz * cy, sz * cy, -sy
    E[..., 0, 1], E[..., 1, 1] = -sz, cz
    E[..., 2, 2] = 1.0
    return E
