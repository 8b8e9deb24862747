"""A candidate placement of m redundant legs: its encoding inside the mounting regions and
what makes it buildable over the workspace (stroke, joint angles, leg-to-leg clearance).

The design vector holds, leg by leg, the base joint (x, y, z in O) and the platform joint
(x, y, z in o) in mm, each coordinate bounded by its mounting region's box.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from stewart_apc.arrays import FloatArray
from stewart_apc.design.workspace import Workspace
from stewart_apc.model.description import Platform
from stewart_apc.model.kinematics import leg_geometry
from stewart_apc.model.pose import MM, dot


@dataclass(frozen=True)
class Placement:
    """Joint centres of the m redundant legs (SI): ``base`` (m, 3) in O, ``top`` (m, 3) in o."""

    base: FloatArray
    top: FloatArray

    @property
    def m(self) -> int:
        return len(self.base)

    def vector(self) -> FloatArray:
        """The design vector (mm)."""
        return np.hstack([self.base, self.top]).reshape(-1) / MM


@dataclass(frozen=True)
class Buildability:
    """How far a placement is from buildable: the worst stroke excess (mm), joint-angle
    excess (deg) and clearance shortfall (mm) over the workspace, each 0 when met."""

    stroke_mm: float
    angle_deg: float
    clearance_mm: float

    @property
    def violation(self) -> float:
        return self.stroke_mm + self.angle_deg + self.clearance_mm

    @property
    def ok(self) -> bool:
        return self.violation == 0.0


def design_bounds(workspace: Workspace, m: int) -> list[tuple[float, float]]:
    """``(lower, upper)`` in mm of each of the 6m design variables."""
    out: list[tuple[float, float]] = []
    for j in range(m):
        region = workspace.region(j, m)
        for lo, hi in (
            (region.base_lower, region.base_upper),
            (region.platform_lower, region.platform_upper),
        ):
            out += [(float(a / MM), float(b / MM)) for a, b in zip(lo, hi, strict=True)]
    return out


def decode(x: FloatArray, m: int) -> Placement:
    """The placement of design vector ``x`` (mm)."""
    legs = np.asarray(x, dtype=float).reshape(m, 6) * MM
    return Placement(base=legs[:, :3].copy(), top=legs[:, 3:].copy())


def placed(platform: Platform, placement: Placement, workspace: Workspace) -> Platform:
    """``platform`` with its redundant legs replaced by ``placement`` (the stroke of the
    first leg's mounting region)."""
    return replace(
        platform,
        redundant_base_joints=placement.base,
        redundant_platform_joints=placement.top,
        redundant_stroke=workspace.region(0, placement.m).stroke,
    )


def buildability(candidate: Platform, workspace: Workspace) -> Buildability:
    """Stroke, joint angles (the platform's cone half-angles about each leg's home axis, as
    :func:`~stewart_apc.model.kinematics.workspace_violations` checks them) and clearance
    of the redundant legs of ``candidate`` over the workspace's poses."""
    m = candidate.n_redundant
    geo = leg_geometry(candidate, workspace.poses)
    home = geo.units[0, 6:]
    lengths = geo.lengths[:, 6:]
    stroke = 0.0
    for j in range(m):
        lo, hi = workspace.region(j, m).stroke
        stroke = max(stroke, float(np.max(np.maximum(lo - lengths[:, j], lengths[:, j] - hi))))
    units = geo.units[:, 6:]
    local = np.einsum("nji,nkj->nki", geo.R, units)
    base_angle = np.degrees(np.arccos(np.clip(np.einsum("nki,ki->nk", units, home), -1, 1)))
    top_angle = np.degrees(np.arccos(np.clip(np.einsum("nki,ki->nk", local, home), -1, 1)))
    angle = max(
        float(np.max(base_angle)) - np.degrees(candidate.base_joint_max_angle),
        float(np.max(top_angle)) - np.degrees(candidate.platform_joint_max_angle),
    )
    starts = np.broadcast_to(candidate.all_base_joints, geo.Rb.shape)
    ends = workspace.poses[:, None, :3] + geo.Rb
    gap = np.inf
    for j in range(6, 6 + m):
        others = [k for k in range(6 + m) if k != j]
        d = segment_distances(
            starts[:, j : j + 1], ends[:, j : j + 1], starts[:, others], ends[:, others]
        )
        gap = min(gap, float(d.min()))
    return Buildability(
        stroke_mm=max(stroke, 0.0) / MM,
        angle_deg=max(angle, 0.0),
        clearance_mm=max(workspace.clearance - gap, 0.0) / MM,
    )


def segment_distances(p1: FloatArray, q1: FloatArray, p2: FloatArray, q2: FloatArray) -> FloatArray:
    """Least distances between segments ``p1 q1`` and ``p2 q2`` (broadcast over leading
    axes, points on the last): the closest points' parameters clamped to [0, 1] in turn."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e = dot(d1, d1), dot(d2, d2)
    b, c, f = dot(d1, d2), dot(d1, r), dot(d2, r)
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > 1e-18 * a * e, np.clip((b * f - c * e) / denom, 0.0, 1.0), 0.0)
        t = (b * s + f) / e
        s = np.where(
            t < 0.0, np.clip(-c / a, 0.0, 1.0), np.where(t > 1.0, np.clip((b - c) / a, 0.0, 1.0), s)
        )
        t = np.clip(t, 0.0, 1.0)
    gap = p1 + d1 * s[..., None] - (p2 + d2 * t[..., None])
    distances: FloatArray = np.sqrt(dot(gap, gap))
    return distances
