r"""The platform's geometry for the compiled kernels' inner loops: one leg's Eq. 4, the
rotation ``R = Rz Ry Rx`` and its quaternion, a wrench moved to the origin of o, and
products of 3-vectors, each writing into arrays its caller owns.

The kernels evaluate these per leg and per sample, where numpy would cost its call
overhead rather than its arithmetic; so they are numba functions that numba inlines into
each kernel (called as separate functions they cost the static model a third of its time
per sample). The numpy functions stay the reference: :func:`leg_unit` is
:func:`stewart_apc.model.kinematics.leg_geometry` for one leg and
:func:`subtract_wrench_at_origin` is :func:`stewart_apc.model.kinematics.wrench_at_origin`
for one sample, which the tests check they agree with; :func:`rotation` compiles
:func:`stewart_apc.model.pose.rotation_rows`, the entries of
:func:`stewart_apc.model.pose.rotation_matrix`, as they are.

numba's on-disk cache keys a kernel on its own source file only, so a change here or in
``rotation_rows`` reaches the kernels that inline it once their cached ``*.nbi``/``*.nbc``
files are deleted.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from numba import njit

from stewart_apc.arrays import FloatArray, IntArray
from stewart_apc.model.pose import rotation_rows

_Row = tuple[float, float, float]
_rotation_rows: Callable[..., tuple[_Row, _Row, _Row]] = njit(cache=True, inline="always")(
    rotation_rows
)


@njit(cache=True, inline="always")
def leg_unit(pose: FloatArray, Rb: FloatArray, base_joint: FloatArray, s: FloatArray) -> float:
    """Eq. 4, ``l s = t + R b - A``, for one leg of one pose: writes ``s`` and returns ``l``
    (``Rb`` is ``R b``). The reference is :func:`stewart_apc.model.kinematics.leg_geometry`."""
    for j in range(3):
        s[j] = pose[j] + Rb[j] - base_joint[j]
    l = math.sqrt(dot(s, s))
    for j in range(3):
        s[j] /= l
    return l


@njit(cache=True, inline="always")
def rotation(rx: float, ry: float, rz: float, R: FloatArray) -> None:
    """``R = Rz(rz) Ry(ry) Rx(rx)``, entry by entry as
    :func:`stewart_apc.model.pose.rotation_rows` states it."""
    r0, r1, r2 = _rotation_rows(
        math.cos(rx), math.cos(ry), math.cos(rz), math.sin(rx), math.sin(ry), math.sin(rz)
    )
    R[0, 0], R[0, 1], R[0, 2] = r0
    R[1, 0], R[1, 1], R[1, 2] = r1
    R[2, 0], R[2, 1], R[2, 2] = r2


@njit(cache=True, inline="always")
def quaternion(rx: float, ry: float, rz: float, q: FloatArray, index: IntArray) -> None:
    """``(x, y, z, w)`` (Pinocchio's order) of ``Rz Ry Rx`` into ``q[index]``: the product
    of the half-angle quaternions of the three turns."""
    cx, cy, cz = math.cos(0.5 * rx), math.cos(0.5 * ry), math.cos(0.5 * rz)
    sx, sy, sz = math.sin(0.5 * rx), math.sin(0.5 * ry), math.sin(0.5 * rz)
    q[index[0]] = cz * cy * sx - sz * sy * cx
    q[index[1]] = cz * sy * cx + sz * cy * sx
    q[index[2]] = sz * cy * cx - cz * sy * sx
    q[index[3]] = cz * cy * cx + sz * sy * sx


@njit(cache=True, inline="always")
def subtract_wrench_at_origin(
    R: FloatArray, point: FloatArray, wrench: FloatArray, W: FloatArray
) -> None:
    """``W -= (F, M + R r x F)``: the wrench ``(F, M)`` at ``point`` ``r`` (in o) about the
    origin of o, in O. The reference is :func:`stewart_apc.model.kinematics.wrench_at_origin`."""
    r0, r1, r2 = dot(R[0], point), dot(R[1], point), dot(R[2], point)
    F0, F1, F2 = wrench[0], wrench[1], wrench[2]
    W[0] -= F0
    W[1] -= F1
    W[2] -= F2
    W[3] -= wrench[3] + r1 * F2 - r2 * F1
    W[4] -= wrench[4] + r2 * F0 - r0 * F2
    W[5] -= wrench[5] + r0 * F1 - r1 * F0


@njit(cache=True, inline="always")
def rotate(R: FloatArray, x: FloatArray, out: FloatArray) -> None:
    """``out = R x``."""
    for j in range(3):
        out[j] = R[j, 0] * x[0] + R[j, 1] * x[1] + R[j, 2] * x[2]


@njit(cache=True, inline="always")
def cross(x: FloatArray, y: FloatArray, out: FloatArray) -> None:
    """``out = x × y``."""
    out[0] = x[1] * y[2] - x[2] * y[1]
    out[1] = x[2] * y[0] - x[0] * y[2]
    out[2] = x[0] * y[1] - x[1] * y[0]


@njit(cache=True, inline="always")
def dot(x: FloatArray, y: FloatArray) -> float:
    """``x · y`` of 3-vectors."""
    return float(x[0] * y[0] + x[1] * y[1] + x[2] * y[2])
