r"""Load-case trajectories of the simulations (Section 4.2) and the experiment (Section 5).

The platform deforms its environment about the interaction point :math:`r_e` (in o): a
load case moves that point and turns the platform about it along one axis, with a small
superposed motion on all three translations. Everything is analytic, so the twist and the
acceleration are exact, and vectorised over time.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from stewart_apc.arrays import FloatArray
from stewart_apc.errors import InputError
from stewart_apc.model.pose import DEG, MM, cross, rotation_angles, rotation_matrix

if TYPE_CHECKING:  # the description layer (pydantic) loads with a platform, not here
    from stewart_apc.model.description import Platform

AXIS_OF = {"x": 0, "y": 1, "z": 2}
KINDS = {"shear": 0, "compression": 0, "bending": 3, "torsion": 3}


@dataclass(frozen=True)
class LoadCase:
    """One degree of freedom driven by ``waveform`` (``sine`` or ``haversine``).

    ``amplitude`` in m (translations) or rad (rotations); ``axis`` 0-5 for
    ``tx ty tz rx ry rz``; ``coupled`` (m) is the small sinusoid superposed on all three
    translations at the same frequency (Section 4.2: 0.1 mm).
    """

    name: str
    axis: int
    amplitude: float
    frequency: float
    cycles: float
    waveform: str = "sine"
    coupled: float = 0.0

    @property
    def duration(self) -> float:
        return self.cycles / self.frequency

    def scaled(self, duration_scale: float) -> LoadCase:
        """The same case run ``1 / duration_scale`` times faster (for quick checks)."""
        if not duration_scale > 0:
            raise InputError("duration_scale", duration_scale, "must be positive")
        return replace(self, frequency=self.frequency / duration_scale)


def _case(
    name: str,
    amplitude_t: float,
    amplitude_r: float,
    *,
    frequency: float,
    cycles: float,
    waveform: str = "sine",
    coupled: float = 0.0,
) -> LoadCase:
    kind, axis = name.split("-")
    k = KINDS[kind] + AXIS_OF[axis]
    amplitude = amplitude_t * MM if k < 3 else amplitude_r * DEG
    return LoadCase(name, k, amplitude, frequency, cycles, waveform, coupled)


OPTIMISATION_CASES = {
    name: _case(name, 3.0, 10.0, frequency=0.1, cycles=3, coupled=0.1 * MM)
    for name in ("shear-x", "shear-y", "compression-z", "bending-x", "bending-y", "torsion-z")
}
"""Section 4.2: +-3 mm or +-10 deg sinusoids at 0.1 Hz, 3 cycles, +-0.1 mm coupled."""

EXPERIMENT_CASES = {
    "shear-x": _case("shear-x", 1.0, 0, frequency=0.02, cycles=3, waveform="haversine"),
    "shear-y": _case("shear-y", 1.0, 0, frequency=0.02, cycles=3, waveform="haversine"),
    "compression-z": _case(
        "compression-z", -0.4, 0, frequency=0.02, cycles=3, waveform="haversine"
    ),
    "bending-x": _case("bending-x", 0, 6.0, frequency=0.01, cycles=3, waveform="haversine"),
    "bending-y": _case("bending-y", 0, 6.0, frequency=0.01, cycles=3, waveform="haversine"),
    "torsion-z": _case("torsion-z", 0, 6.0, frequency=0.02, cycles=3, waveform="haversine"),
}
"""Section 5: haversines, shear 1 mm, compression 0.4 mm, bending 6 deg (0.01 Hz),
torsion 6 deg; 0.02 Hz, 3 cycles."""


def case_named(name: str, cases: dict[str, LoadCase]) -> LoadCase:
    if name not in cases:
        raise InputError("case", name, f"unknown load case; cases: {' '.join(cases)}")
    return cases[name]


def waveform(case: LoadCase, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Unit waveform and its first two time derivatives at times ``t``."""
    w = 2 * np.pi * case.frequency
    if case.waveform == "sine":
        return _sine(w, t)
    if case.waveform == "haversine":
        return 0.5 * (1 - np.cos(w * t)), 0.5 * w * np.sin(w * t), 0.5 * w * w * np.cos(w * t)
    raise InputError("waveform", case.waveform, "must be sine or haversine")


def _sine(w: float, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    return np.sin(w * t), w * np.cos(w * t), -w * w * np.sin(w * t)


def displacement(case: LoadCase, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The interaction point's displacement and rotation vector ``(N, 6)`` with rates."""
    t = np.asarray(t, dtype=float)
    f, df, ddf = waveform(case, t)
    out = [np.zeros((len(t), 6)) for _ in range(3)]
    for arr, unit in zip(out, (f, df, ddf), strict=True):
        arr[:, case.axis] += case.amplitude * unit
    if case.coupled:
        for arr, unit in zip(out, _sine(2 * np.pi * case.frequency, t), strict=True):
            arr[:, :3] += case.coupled * unit[:, None]
    return out[0], out[1], out[2]


def platform_trajectory(
    platform: Platform, case: LoadCase, t: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    r"""Poses, twists and accelerations ``(N, 6)`` of o that move the interaction point by
    the load case's displacement and turn the platform about it.

    With :math:`p_e = t + R r_e` prescribed and :math:`R = \mathrm{Rot}(\theta) R_0`
    (one axis, so :math:`\omega = \dot\theta`): :math:`\dot t = \dot p_e - \omega \times R r_e`
    and :math:`\ddot t = \ddot p_e - \alpha \times R r_e - \omega \times (\omega \times R r_e)`.
    """
    d, dd, ddd = displacement(case, t)
    R0 = rotation_matrix(platform.home[3:])
    R = rotation_matrix(d[:, 3:]) @ R0
    r = R @ platform.interaction_point
    p_e = platform.home[:3] + R0 @ platform.interaction_point + d[:, :3]
    pose = np.concatenate([p_e - r, rotation_angles(R)], axis=-1)
    w, al = dd[:, 3:], ddd[:, 3:]
    twist = np.concatenate([dd[:, :3] - cross(w, r), w], axis=-1)
    accel = np.concatenate([ddd[:, :3] - cross(al, r) - cross(w, cross(w, r)), al], axis=-1)
    return pose, twist, accel
