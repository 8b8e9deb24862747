"""Leg kinematics of the 6+m-leg platform (Eqs. 4-8, 14), vectorised over poses.

A pose is ``(x, y, z, rx, ry, rz)`` in m/rad with ``R = Rz Ry Rx``; a twist ``(v, omega)``
and an acceleration ``(a, alpha)`` are those of the origin of o, expressed in O. Every
function takes a leading batch axis ``N`` (a single pose is a batch of one) and covers all
``n = 6 + m`` legs, the redundant ones last.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from stewart_apc.arrays import FloatArray
from stewart_apc.errors import ConvergenceError, InputError, WorkspaceError
from stewart_apc.model.pose import (
    cross,
    dot,
    euler_rate_matrix,
    pose_to_edge,
    rotation_matrix,
)

if TYPE_CHECKING:  # the description layer (pydantic) loads with a platform, not here
    from stewart_apc.model.description import Platform


@dataclass(frozen=True)
class LegGeometry:
    """Inverse kinematics of N poses (Eq. 4): everything later equations reuse.

    ``R`` (N, 3, 3); ``Rb`` ``R b_i`` (N, n, 3); ``lengths`` ``l_i`` (N, n); ``units``
    ``s_i`` (N, n, 3), from the base joint towards the platform joint.
    """

    R: FloatArray
    Rb: FloatArray
    lengths: FloatArray
    units: FloatArray

    @property
    def jacobian(self) -> FloatArray:
        """``(N, n, 6)``: row i is ``[s_i, R b_i x s_i]``, so ``l_dot = J [v; omega]``."""
        return np.concatenate([self.units, cross(self.Rb, self.units)], axis=-1)


@dataclass(frozen=True)
class LegMotion:
    """Leg rates and accelerations for N states (Eqs. 5-8, 14), all in O.

    ``rates`` ``l_dot`` (N, n) (5); ``omega`` ``omega_i`` (N, n, 3) (6); ``alpha``
    ``alpha_i`` (N, n, 3) (7); ``accelerations`` ``l_ddot`` (N, n) (14).
    """

    rates: FloatArray
    omega: FloatArray
    alpha: FloatArray
    accelerations: FloatArray

    def cog_acceleration(self, units: FloatArray, distance: float) -> FloatArray:
        """Eq. 8: ``a_g = d (alpha_i x s_i + omega_i x (omega_i x s_i))`` for a point a
        fixed distance ``d`` along the leg from ``A_i``.

        :implements: Eq. 8
        """
        w = self.omega
        return distance * (cross(self.alpha, units) + cross(w, cross(w, units)))


def as_batch(x: FloatArray, width: int, name: str) -> FloatArray:
    """``(width,)`` or ``(N, width)`` finite array to ``(N, width)``; names the field.

    The result is C-contiguous and writeable float64 (a copy only when the input is not):
    the compiled kernels are specialised per array type, and one type means one compile.
    """
    arr = np.require(x, np.float64, ("C", "W"))
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != width:
        raise InputError(name, arr.tolist(), f"expected shape ({width},) or (N, {width})")
    if not np.isfinite(arr).all():
        raise InputError(name, arr.tolist(), "must be finite (found NaN or inf)")
    return arr


def as_batch_of(x: FloatArray | None, n: int, width: int, name: str) -> FloatArray:
    """:func:`as_batch` for ``n`` samples: one row serves them all, and ``None`` is zeros."""
    if x is None:
        return np.zeros((n, width))
    arr = as_batch(x, width, name)
    return arr if len(arr) == n else np.repeat(arr, n, axis=0)


def leg_geometry(platform: Platform, pose: FloatArray) -> LegGeometry:
    """Eq. 4, ``l_i s_i = t + R b_i - A_i``, for poses ``(N, 6)`` or ``(6,)``.

    :implements: Eq. 4
    """
    pose = as_batch(pose, 6, "pose")
    R = rotation_matrix(pose[:, 3:])
    Rb = platform.all_platform_joints @ np.swapaxes(R, 1, 2)
    vec = pose[:, None, :3] + Rb - platform.all_base_joints[None]
    lengths = np.sqrt(dot(vec, vec))  # what np.linalg.norm computes, without its overhead
    return LegGeometry(R=R, Rb=Rb, lengths=lengths, units=vec / lengths[..., None])


def leg_motion(geometry: LegGeometry, twist: FloatArray, accel: FloatArray) -> LegMotion:
    """Eqs. 5-7 and 14 for twists and accelerations ``(N, 6)`` of point o, in O.

    :implements: Eqs. 5-7, 14
    """
    n_poses = len(geometry.lengths)
    twist = as_batch_of(twist, n_poses, 6, "twist")
    accel = as_batch_of(accel, n_poses, 6, "acceleration")
    s, Rb, l = geometry.units, geometry.Rb, geometry.lengths[..., None]
    v, w = twist[:, None, :3], twist[:, None, 3:]
    a, al = accel[:, None, :3], accel[:, None, 3:]
    vB = v + cross(w, Rb)
    aB = a + cross(al, Rb) + cross(w, cross(w, Rb))
    rates = dot(s, vB)
    omega = cross(s, vB) / l
    alpha = (cross(s, aB) - 2.0 * rates[..., None] * omega) / l
    acc = dot(s, aB) + geometry.lengths * dot(omega, omega)
    return LegMotion(rates=rates, omega=omega, alpha=alpha, accelerations=acc)


def wrench_at_origin(geometry: LegGeometry, point: FloatArray, wrench: FloatArray) -> FloatArray:
    """Wrenches ``(N, 6)`` at ``point`` (in o) moved to the origin of o, in O."""
    r = geometry.R @ np.asarray(point, dtype=float)
    return np.concatenate([wrench[:, :3], wrench[:, 3:] + cross(r, wrench[:, :3])], axis=-1)


def workspace_violations(platform: Platform, geometry: LegGeometry) -> list[list[str]]:
    """Per pose, the reasons it is outside the workspace (empty list when inside)."""
    strokes = platform.strokes()
    home = leg_geometry(platform, platform.home)
    cos_base = np.einsum("nki,ki->nk", geometry.units, home.units[0])
    s_local = np.einsum("nji,nkj->nki", geometry.R, geometry.units)
    cos_top = np.einsum("nki,ki->nk", s_local, home.units[0])
    J6 = geometry.jacobian[:, :6, :]
    cond = np.linalg.cond(J6)
    out: list[list[str]] = []
    for n in range(len(geometry.lengths)):
        why = []
        for k, length in enumerate(geometry.lengths[n]):
            lo, hi = strokes[k]
            if not lo <= length <= hi:
                why.append(
                    f"leg {k + 1} length {length * 1e3:.1f} mm outside stroke "
                    f"[{lo * 1e3:.1f}, {hi * 1e3:.1f}] mm"
                )
        for k in range(geometry.lengths.shape[1]):
            if cos_base[n, k] < np.cos(platform.base_joint_max_angle):
                why.append(f"leg {k + 1} base joint angle {_angle(cos_base[n, k]):.1f} deg")
            if cos_top[n, k] < np.cos(platform.platform_joint_max_angle):
                why.append(f"leg {k + 1} platform joint angle {_angle(cos_top[n, k]):.1f} deg")
        if not cond[n] < platform.max_condition:
            why.append(f"singular: Jacobian condition {cond[n]:.3g} >= {platform.max_condition}")
        out.append(why)
    return out


def check_workspace(platform: Platform, pose: FloatArray) -> LegGeometry:
    """Inverse kinematics that raises :class:`WorkspaceError` for an unreachable or singular
    pose, naming the first offending pose and why."""
    geometry = leg_geometry(platform, pose)
    for n, why in enumerate(workspace_violations(platform, geometry)):
        if why:
            shown = pose_to_edge(np.asarray(pose, dtype=float).reshape(-1, 6)[n]).round(3)
            raise WorkspaceError("pose", shown.tolist(), "; ".join(why))
    return geometry


def forward_kinematics(
    platform: Platform,
    lengths: FloatArray,
    guess: FloatArray | None = None,
    tol: float = 1e-12,
    max_iter: int = 50,
) -> FloatArray:
    """Pose ``(N, 6)`` from the six leg lengths ``(N, 6)`` by Newton iteration on Eq. 4.

    The pose is updated through the Jacobian with the angle rates mapped to ``omega``;
    raises :class:`ConvergenceError` naming the first pose that did not converge.
    """
    target = as_batch(lengths, 6, "lengths")
    pose = np.broadcast_to(
        as_batch(platform.home if guess is None else guess, 6, "guess"), target.shape
    ).copy()
    for _ in range(max_iter):
        geo = leg_geometry(platform, pose)
        residual = geo.lengths[:, :6] - target
        if np.all(np.abs(residual) < tol):
            return pose
        J = geo.jacobian[:, :6, :].copy()
        J[:, :, 3:] = np.einsum("nki,nij->nkj", J[:, :, 3:], euler_rate_matrix(pose[:, 3:]))
        pose -= np.linalg.solve(J, residual[..., None])[..., 0]
        if not np.all(np.isfinite(pose)):
            break
    bad = int(
        np.argmax(
            np.any(~np.isfinite(pose), axis=1)
            | np.any(
                np.abs(leg_geometry(platform, np.nan_to_num(pose)).lengths[:, :6] - target) >= tol,
                axis=1,
            )
        )
    )
    raise ConvergenceError(
        f"forward kinematics did not converge in {max_iter} iterations for lengths "
        f"{(target[bad] * 1e3).round(3).tolist()} mm"
    )


def _angle(cos: float) -> float:
    return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))
