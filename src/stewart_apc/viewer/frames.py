"""What the view shows at each instant: pose, leg forces, preloads and external wrench,
either for one instant (leg forces from Eq. 15) or read from a simulation log."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from stewart_apc.arrays import FloatArray
from stewart_apc.dynamics import make_model
from stewart_apc.errors import InputError, WorkspaceError
from stewart_apc.model.description import Platform
from stewart_apc.model.kinematics import check_workspace
from stewart_apc.timeseries import POSE_COLUMNS, WRENCH_COLUMNS, Columns

LEG_COLUMNS = tuple(f"leg_{k}_N" for k in range(1, 7))
MAX_FRAMES = 300


@dataclass(frozen=True)
class PlatformFrames:
    """N instants (SI): ``t`` (N,), ``pose`` (N, 6) of o in O, ``leg_forces`` (N, 6) of
    legs 1-6 and ``preload`` (N, m) of the redundant legs (compression positive),
    ``wrench`` (N, 6) that the environment applies at the interaction point, in O."""

    t: FloatArray
    pose: FloatArray
    leg_forces: FloatArray
    preload: FloatArray
    wrench: FloatArray

    def __len__(self) -> int:
        return len(self.t)


def instant_frames(
    platform: Platform, pose: FloatArray, preload: FloatArray, wrench: FloatArray
) -> PlatformFrames:
    """One instant at rest: leg forces ``a + B f_r`` of the quasi-static model (Eq. 15)."""
    check_workspace(platform, pose)
    forces = make_model("static", platform).affine(pose, wrench=wrench).leg_forces(preload)
    return PlatformFrames(
        t=np.zeros(1),
        pose=np.asarray(pose, dtype=float).reshape(1, 6),
        leg_forces=forces,
        preload=np.asarray(preload, dtype=float).reshape(1, -1),
        wrench=np.asarray(wrench, dtype=float).reshape(1, 6),
    )


def log_frames(
    platform: Platform,
    columns: Columns,
    source: str | Path,
    max_frames: int = MAX_FRAMES,
) -> PlatformFrames:
    """The frames of an optimisation simulation log (``stewart-apc simulate optimisation
    --out``), at most ``max_frames`` of them evenly spread over the run; a log that does not
    fit ``platform`` (columns, number of legs, reachable poses) raises :class:`InputError`."""
    where = str(source)
    m = platform.n_redundant
    preload_columns = tuple(f"preload_{j}_N" for j in range(1, m + 1))
    _check_leg_count(columns, where, r"preload_(\d+)_N", m, f"{platform.name} has {m} redundant")
    _check_leg_count(columns, where, r"leg_(\d+)_N", 6, "the platform has 6 position-controlled")
    required = ("t_s", *POSE_COLUMNS, *WRENCH_COLUMNS, *LEG_COLUMNS, *preload_columns)
    missing = [name for name in required if name not in columns]
    if missing:
        raise InputError(
            "log",
            where,
            f"missing columns {', '.join(missing)} (expected a log written by "
            "'stewart-apc simulate optimisation --out')",
        )
    values = {}
    for name in required:
        try:
            column = np.asarray(columns[name], dtype=float)
        except ValueError:
            raise InputError("log", where, f"column {name} is not numeric") from None
        if not np.all(np.isfinite(column)):
            raise InputError("log", where, f"column {name} has NaN or infinite values")
        values[name] = column
    t = values["t_s"]
    if len(t) == 0:
        raise InputError("log", where, "has no rows")
    if np.any(np.diff(t) <= 0.0):
        raise InputError("log", where, "column t_s is not strictly increasing")
    keep = np.unique(np.linspace(0, len(t) - 1, min(len(t), max_frames)).round().astype(int))
    pose = np.column_stack([values[c] for c in POSE_COLUMNS])[keep]
    try:
        check_workspace(platform, pose)
    except WorkspaceError as exc:
        raise InputError(
            "log", where, f"its poses do not fit platform {platform.name}: {exc}"
        ) from None
    return PlatformFrames(
        t=t[keep],
        pose=pose,
        leg_forces=np.column_stack([values[c] for c in LEG_COLUMNS])[keep],
        preload=np.column_stack([values[c] for c in preload_columns])[keep],
        wrench=np.column_stack([values[c] for c in WRENCH_COLUMNS])[keep],
    )


def _check_leg_count(columns: Columns, where: str, pattern: str, expected: int, what: str) -> None:
    numbers = sorted(int(m.group(1)) for name in columns if (m := re.fullmatch(pattern, name)))
    if numbers and numbers[-1] > expected:
        shown = pattern.replace(r"(\d+)", str(numbers[-1])).replace("\\", "")
        raise InputError(
            "log", where, f"has a column {shown} for {numbers[-1]} legs, but {what} legs"
        )
