"""Preload distribution efficiency (Section 4.1, Fig. 9, Table 3).

Under a unit compressive redundant preload, with massless legs and no gravity, leg i
carries the preload ratio :math:`r_i = f_i / f_7`, which is column ``B[:, 0]`` of the affine
model (Eq. 15, :math:`b(x) = -(J^T)^{-1} J_7^T`). A pose distributes preload usefully when
all six ratios share one sign (Eq. 17 holds) and each is outside the low-efficiency zone
:math:`|r_i| < 0.05`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from stewart_apc.affine import affine_from_platform_wrench
from stewart_apc.description import Platform
from stewart_apc.errors import InputError
from stewart_apc.kinematics import leg_geometry, workspace_violations
from stewart_apc.pose import DEG, MM, rotation_matrix

AXES = ("tx", "ty", "tz", "rx", "ry", "rz")
LOW_EFFICIENCY = 0.05


@dataclass(frozen=True)
class EfficiencySweep:
    """Preload ratios along one axis. ``values`` in edge units (mm or deg); ``ratios``
    ``(N, 6)``; ``reachable`` per point (inside the workspace)."""

    platform: str
    axis: str
    values: np.ndarray
    ratios: np.ndarray
    reachable: np.ndarray

    @property
    def unit(self) -> str:
        return "mm" if self.axis.startswith("t") else "deg"

    @property
    def min_abs(self) -> np.ndarray:
        return np.abs(self.ratios).min(axis=1)

    @property
    def same_sign(self) -> np.ndarray:
        return np.all(self.ratios > 0, axis=1) | np.all(self.ratios < 0, axis=1)

    @property
    def usable_mask(self) -> np.ndarray:
        return self.reachable & self.same_sign & (self.min_abs >= LOW_EFFICIENCY)

    @property
    def usable(self) -> tuple[float, float] | None:
        """The contiguous usable range of sampled values around home (value 0), or None."""
        return _range_around_zero(self.values, self.usable_mask)

    @property
    def reachable_range(self) -> tuple[float, float] | None:
        return _range_around_zero(self.values, self.reachable)

    @property
    def lowest_ratio(self) -> float | None:
        """Smallest ``|r_i|`` over the usable range (Table 3's last columns)."""
        span = self.usable
        if span is None:
            return None
        inside = (self.values >= span[0]) & (self.values <= span[1])
        return float(self.min_abs[inside].min())

    def to_json(self) -> dict:
        usable, lowest = self.usable, self.lowest_ratio
        return {
            "platform": self.platform,
            "axis": self.axis,
            "unit": self.unit,
            "points": [
                {
                    "value": float(v),
                    "ratios": [round(float(r), 6) for r in row],
                    "min_abs": round(float(m), 6),
                    "same_sign": bool(s),
                    "reachable": bool(ok),
                }
                for v, row, m, s, ok in zip(
                    self.values,
                    self.ratios,
                    self.min_abs,
                    self.same_sign,
                    self.reachable,
                    strict=True,
                )
            ],
            "usable": None if usable is None else [float(usable[0]), float(usable[1])],
            "lowest_ratio": None if lowest is None else round(lowest, 6),
        }


def axis_poses(platform: Platform, axis: str, values: np.ndarray) -> np.ndarray:
    """Poses ``(N, 6)`` displaced from home along ``axis`` by ``values`` (mm or deg).

    Rotations turn about the platform's virtual centre of rotation ``c`` (in o), which stays
    put: :math:`t = t_0 + R_0 c - R c`.
    """
    if axis not in AXES:
        raise InputError("axis", axis, f"must be one of {', '.join(AXES)}")
    values = np.asarray(values, dtype=float)
    k = AXES.index(axis)
    poses = np.tile(platform.home, (len(values), 1))
    if k < 3:
        poses[:, k] += values * MM
        return poses
    poses[:, k] += values * DEG
    R0 = rotation_matrix(platform.home[3:])
    R = rotation_matrix(poses[:, 3:])
    c = platform.centre_of_rotation
    poses[:, :3] = platform.home[:3] + R0 @ c - R @ c
    return poses


def preload_ratios(platform: Platform, poses: np.ndarray) -> np.ndarray:
    """``(N, 6, m)``: ``B`` of Eq. 15 at each pose, the legs' forces per newton of preload."""
    geo = leg_geometry(platform, poses)
    zero = np.zeros((len(geo.lengths), 6))
    return affine_from_platform_wrench(geo.jacobian, zero).B


def sweep(
    platform: Platform, axis: str, start: float, stop: float, step: float, leg: int = 0
) -> EfficiencySweep:
    """Ratios at ``start, start + step, ..., stop`` along ``axis`` for redundant leg ``leg``."""
    if not step > 0:
        raise InputError("step", step, "must be positive")
    if not stop >= start:
        raise InputError("to", stop, f"must not be below from = {start}")
    values = np.round(np.arange(start, stop + step * 1e-9, step), 9)
    if len(values) > 100_000:
        raise InputError("step", step, f"gives {len(values)} points; use a coarser step")
    poses = axis_poses(platform, axis, values)
    reachable = np.array(
        [not why for why in workspace_violations(platform, leg_geometry(platform, poses))]
    )
    return EfficiencySweep(
        platform=platform.name,
        axis=axis,
        values=values,
        ratios=preload_ratios(platform, poses)[:, :, leg],
        reachable=reachable,
    )


def full_range_sweep(platform: Platform, axis: str, step: float | None = None) -> EfficiencySweep:
    """A sweep over the whole reachable range of ``axis`` around home (stroke, joint-angle
    and conditioning limits), at ``step`` (default 1 mm or 0.25 deg)."""
    step = step or (1.0 if axis.startswith("t") else 0.25)
    limit = 400.0 if axis.startswith("t") else 60.0
    wide = sweep(platform, axis, -limit, limit, step)
    span = wide.reachable_range
    if span is None:
        raise InputError("platform", platform.name, "its home pose is outside its workspace")
    keep = (wide.values >= span[0]) & (wide.values <= span[1])
    return replace(
        wide, values=wide.values[keep], ratios=wide.ratios[keep], reachable=wide.reachable[keep]
    )


def _range_around_zero(values: np.ndarray, mask: np.ndarray) -> tuple[float, float] | None:
    if not mask.any():
        return None
    centre = int(np.argmin(np.abs(values)))
    if not mask[centre]:
        return None
    lo = hi = centre
    while lo > 0 and mask[lo - 1]:
        lo -= 1
    while hi < len(values) - 1 and mask[hi + 1]:
        hi += 1
    return float(values[lo]), float(values[hi])
