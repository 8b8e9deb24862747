"""Platform description: the one source of truth for a 6+m-leg platform.

A description is a TOML file (mm, degrees, kg, N at the edge; see ``docs/platform-toml.md``)
read into frozen SI values. Presets ship in ``urdf/`` beside the URDFs generated from them.
Every field is validated on load; a bad one raises :class:`InputError` naming it.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from stewart_apc.errors import InputError
from stewart_apc.pose import DEG, MM

URDF_DIR = Path(__file__).resolve().parents[2] / "urdf"
SIGNS = ("both", "compression", "tension")


@dataclass(frozen=True)
class LegInertia:
    """Mass properties of one kind of leg (SI).

    The cylinder hangs from the base (universal) joint with its centre of gravity a fixed
    distance ``cylinder_com`` along the leg axis from ``A_i`` (Table 4: 240 mm). The piston
    slides along the axis; its centre of gravity sits ``piston_com`` back from ``B_i``
    towards ``A_i``. Inertias are principal moments ``(transverse, transverse, axial)``
    about each body's centre of gravity, in a frame whose z axis is the leg axis.
    """

    cylinder_mass: float
    cylinder_com: float
    cylinder_inertia: np.ndarray
    piston_mass: float
    piston_com: float
    piston_inertia: np.ndarray

    @property
    def massless(self) -> bool:
        return self.cylinder_mass == 0.0 and self.piston_mass == 0.0

    def without_mass(self) -> LegInertia:
        """The same leg with no mass or inertia (centres of gravity kept)."""
        return replace(
            self,
            cylinder_mass=0.0,
            cylinder_inertia=np.zeros(3),
            piston_mass=0.0,
            piston_inertia=np.zeros(3),
        )


@dataclass(frozen=True)
class ActuatorLimits:
    """Backlash-free and payload limits of Eqs. 1, 16-18 and the search settings of Fig. 5.

    ``redundant_min``/``redundant_max`` bound ``|f_r|``; ``redundant_sign`` says which signs
    the redundant actuator may take (a shock absorber, for example, only pushes).
    """

    threshold: float
    max_force: float
    redundant_min: float
    redundant_max: float
    redundant_sign: str
    margin: float
    resolution: float
    step: float
    initial: float


@dataclass(frozen=True)
class Platform:
    """A redundantly actuated Stewart platform in SI units.

    ``base_joints`` ``A_i`` (6, 3) in O; ``platform_joints`` ``b_i`` (6, 3) in o; the
    redundant legs' joints are (m, 3). ``home`` is the nominal pose ``(x, y, z, rx, ry, rz)``
    in m/rad. ``interaction_point`` ``r_e`` and ``centre_of_rotation`` are in o.
    """

    name: str
    summary: str
    base_joints: np.ndarray
    platform_joints: np.ndarray
    redundant_base_joints: np.ndarray
    redundant_platform_joints: np.ndarray
    home: np.ndarray
    stroke: tuple[float, float]
    redundant_stroke: tuple[float, float]
    base_joint_max_angle: float
    platform_joint_max_angle: float
    max_condition: float
    platform_mass: float
    platform_com: np.ndarray
    platform_inertia: np.ndarray
    interaction_point: np.ndarray
    centre_of_rotation: np.ndarray
    leg: LegInertia
    redundant_leg: LegInertia
    limits: ActuatorLimits
    gravity: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, -9.81]))
    source: str = ""

    @property
    def n_redundant(self) -> int:
        return len(self.redundant_base_joints)

    @cached_property
    def all_base_joints(self) -> np.ndarray:
        """``(6 + m, 3)``: legs 1-6 then the redundant legs."""
        return np.vstack([self.base_joints, self.redundant_base_joints])

    @cached_property
    def all_platform_joints(self) -> np.ndarray:
        return np.vstack([self.platform_joints, self.redundant_platform_joints])

    def leg_inertias(self) -> list[LegInertia]:
        """One :class:`LegInertia` per leg, legs 1-6 then the redundant legs."""
        return [self.leg] * 6 + [self.redundant_leg] * self.n_redundant

    def strokes(self) -> np.ndarray:
        """``(6 + m, 2)`` leg length limits."""
        return np.array([self.stroke] * 6 + [self.redundant_stroke] * self.n_redundant)

    def with_massless_legs(self) -> Platform:
        """The same platform with massless legs (the quasi-static limit of the paper)."""
        return replace(
            self, leg=self.leg.without_mass(), redundant_leg=self.redundant_leg.without_mass()
        )

    def without_gravity(self) -> Platform:
        return replace(self, gravity=np.zeros(3))

    def to_toml_dict(self) -> dict[str, Any]:
        """The edge-unit TOML table that :func:`platform_from_dict` reads back."""
        return {
            "name": self.name,
            "summary": self.summary,
            "geometry": {
                "base_joints_mm": _mm(self.base_joints),
                "platform_joints_mm": _mm(self.platform_joints),
                "home_pose": [*_mm(self.home[:3]), *_deg(self.home[3:])],
                "stroke_mm": _mm(np.array(self.stroke)),
                "base_joint_max_deg": _deg(self.base_joint_max_angle),
                "platform_joint_max_deg": _deg(self.platform_joint_max_angle),
                "max_condition": self.max_condition,
                "gravity_m_s2": self.gravity.tolist(),
            },
            "redundant": {
                "base_joints_mm": _mm(self.redundant_base_joints),
                "platform_joints_mm": _mm(self.redundant_platform_joints),
                "stroke_mm": _mm(np.array(self.redundant_stroke)),
            },
            "platform": {
                "mass_kg": self.platform_mass,
                "com_mm": _mm(self.platform_com),
                "inertia_kgm2": self.platform_inertia.tolist(),
                "interaction_point_mm": _mm(self.interaction_point),
                "centre_of_rotation_mm": _mm(self.centre_of_rotation),
            },
            "legs": _leg_dict(self.leg),
            "redundant_leg": _leg_dict(self.redundant_leg),
            "limits": {
                "threshold_N": self.limits.threshold,
                "max_force_N": self.limits.max_force,
                "redundant_min_N": self.limits.redundant_min,
                "redundant_max_N": self.limits.redundant_max,
                "redundant_sign": self.limits.redundant_sign,
                "margin_N": self.limits.margin,
                "resolution_N": self.limits.resolution,
                "step_N": self.limits.step,
                "initial_N": self.limits.initial,
            },
        }


def available_presets() -> list[str]:
    return sorted(p.stem for p in URDF_DIR.glob("*.toml"))


def load_platform(spec: str | Path) -> Platform:
    """A preset name (``paper-upper``), or a path to a platform TOML or generated URDF."""
    path = Path(spec)
    if path.suffix.lower() == ".urdf":
        from stewart_apc.urdf import platform_from_urdf

        return platform_from_urdf(path)
    if path.suffix.lower() != ".toml":
        path = URDF_DIR / f"{spec}.toml"
        if not path.is_file():
            raise InputError(
                "platform", str(spec), f"unknown preset; presets: {', '.join(available_presets())}"
            )
    if not path.is_file():
        raise InputError("platform", str(spec), "no such file")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise InputError("platform", str(path), f"malformed TOML: {exc}") from None
    return platform_from_dict(data, source=str(path))


def platform_from_dict(data: dict[str, Any], source: str = "") -> Platform:
    """Validate an edge-unit description table (the TOML layout) into a :class:`Platform`."""
    r = _Reader(data, "")
    name = r.string("name")
    summary = r.string("summary", default="")
    g = r.table("geometry")
    red = r.table("redundant")
    plat = r.table("platform")
    legs = r.table("legs")
    red_leg = r.table("redundant_leg")
    lim = r.table("limits")
    r.done()

    base = g.array("base_joints_mm", (6, 3)) * MM
    top = g.array("platform_joints_mm", (6, 3)) * MM
    home_edge = g.array("home_pose", (6,))
    home = np.concatenate([home_edge[:3] * MM, home_edge[3:] * DEG])
    stroke = g.interval("stroke_mm", scale=MM)
    base_max = g.positive("base_joint_max_deg", upper=90.0) * DEG
    top_max = g.positive("platform_joint_max_deg", upper=90.0) * DEG
    max_cond = g.positive("max_condition")
    gravity = g.array("gravity_m_s2", (3,), default=[0.0, 0.0, -9.81])
    g.done()

    red_base = red.array("base_joints_mm", (-1, 3)) * MM
    red_top = red.array("platform_joints_mm", (len(red_base), 3)) * MM
    red_stroke = red.interval("stroke_mm", scale=MM)
    red.done()
    if len(red_base) < 1:
        raise InputError("redundant.base_joints_mm", [], "at least one redundant leg is needed")

    mass = plat.nonnegative("mass_kg")
    com = plat.array("com_mm", (3,)) * MM
    inertia = plat.array("inertia_kgm2", (3, 3))
    if not np.allclose(inertia, inertia.T) or np.linalg.eigvalsh(inertia).min() < -1e-12:
        raise InputError(
            "platform.inertia_kgm2", inertia.tolist(), "must be symmetric positive semidefinite"
        )
    interaction = plat.array("interaction_point_mm", (3,)) * MM
    centre = plat.array("centre_of_rotation_mm", (3,)) * MM
    plat.done()

    limits = _limits(lim)
    _check_joints("geometry.base_joints_mm", np.vstack([base, red_base]))
    _check_joints("geometry.platform_joints_mm", np.vstack([top, red_top]))
    return Platform(
        name=name,
        summary=summary,
        base_joints=base,
        platform_joints=top,
        redundant_base_joints=red_base,
        redundant_platform_joints=red_top,
        home=home,
        stroke=stroke,
        redundant_stroke=red_stroke,
        base_joint_max_angle=base_max,
        platform_joint_max_angle=top_max,
        max_condition=max_cond,
        platform_mass=mass,
        platform_com=com,
        platform_inertia=inertia,
        interaction_point=interaction,
        centre_of_rotation=centre,
        leg=_leg(legs),
        redundant_leg=_leg(red_leg),
        limits=limits,
        gravity=gravity,
        source=source,
    )


def _leg(r: _Reader) -> LegInertia:
    leg = LegInertia(
        cylinder_mass=r.nonnegative("cylinder_mass_kg"),
        cylinder_com=r.nonnegative("cylinder_com_mm") * MM,
        cylinder_inertia=r.array("cylinder_inertia_kgm2", (3,), nonnegative=True),
        piston_mass=r.nonnegative("piston_mass_kg"),
        piston_com=r.nonnegative("piston_com_mm") * MM,
        piston_inertia=r.array("piston_inertia_kgm2", (3,), nonnegative=True),
    )
    r.done()
    return leg


def _limits(r: _Reader) -> ActuatorLimits:
    lim = ActuatorLimits(
        threshold=r.positive("threshold_N"),
        max_force=r.positive("max_force_N"),
        redundant_min=r.nonnegative("redundant_min_N"),
        redundant_max=r.positive("redundant_max_N"),
        redundant_sign=r.choice("redundant_sign", SIGNS, default="both"),
        margin=r.nonnegative("margin_N"),
        resolution=r.positive("resolution_N"),
        step=r.positive("step_N"),
        initial=r.number("initial_N"),
    )
    r.done()
    p = r.prefix
    if lim.threshold + lim.margin >= lim.max_force - lim.margin:
        raise InputError(
            f"{p}threshold_N",
            lim.threshold,
            f"the safe zone [threshold + margin, max_force - margin] is empty "
            f"(max_force_N = {lim.max_force}, margin_N = {lim.margin})",
        )
    if lim.redundant_min >= lim.redundant_max:
        raise InputError(
            f"{p}redundant_min_N",
            lim.redundant_min,
            f"must be below redundant_max_N = {lim.redundant_max}",
        )
    if not lim.redundant_min <= abs(lim.initial) <= lim.redundant_max:
        raise InputError(
            f"{p}initial_N",
            lim.initial,
            f"|initial_N| must lie in [redundant_min_N, redundant_max_N] = "
            f"[{lim.redundant_min}, {lim.redundant_max}]",
        )
    if (lim.redundant_sign == "compression" and lim.initial < 0) or (
        lim.redundant_sign == "tension" and lim.initial > 0
    ):
        raise InputError(
            f"{p}initial_N", lim.initial, f"contradicts redundant_sign = {lim.redundant_sign!r}"
        )
    return lim


def _check_joints(name: str, points: np.ndarray) -> None:
    d = np.linalg.norm(points[:, None, :] - points[None, :, :], axis=-1)
    d[np.diag_indices(len(points))] = np.inf
    i, j = np.unravel_index(np.argmin(d), d.shape)
    if d[i, j] < 1e-6:
        raise InputError(
            f"{name}[{i}]",
            (points[i] / MM).tolist(),
            f"coincides with joint {j} (legs are numbered from 0, redundant legs after the six)",
        )


class _Reader:
    """Reads one TOML table, naming ``prefix.key`` in every error and refusing unknown keys."""

    def __init__(self, data: Any, prefix: str):
        if not isinstance(data, dict):
            raise InputError(prefix.rstrip(".") or "platform", data, "must be a table")
        self.data = data
        self.prefix = prefix
        self.seen: set[str] = set()

    def _get(self, key: str, default: Any = None) -> Any:
        self.seen.add(key)
        if key not in self.data:
            if default is not None:
                return default
            raise InputError(self.prefix + key, None, "missing key")
        return self.data[key]

    def done(self) -> None:
        unknown = sorted(set(self.data) - self.seen)
        if unknown:
            raise InputError(self.prefix + unknown[0], self.data[unknown[0]], "unknown key")

    def table(self, key: str) -> _Reader:
        return _Reader(self._get(key), f"{self.prefix}{key}.")

    def string(self, key: str, default: str | None = None) -> str:
        value = self._get(key, default)
        if not isinstance(value, str):
            raise InputError(self.prefix + key, value, "must be a string")
        return value

    def choice(self, key: str, options: tuple[str, ...], default: str) -> str:
        value = self.string(key, default)
        if value not in options:
            raise InputError(self.prefix + key, value, f"must be one of {', '.join(options)}")
        return value

    def number(self, key: str) -> float:
        value = self._get(key)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise InputError(self.prefix + key, value, "must be a number")
        if not math.isfinite(value):
            raise InputError(self.prefix + key, value, "must be finite")
        return float(value)

    def nonnegative(self, key: str) -> float:
        value = self.number(key)
        if value < 0:
            raise InputError(self.prefix + key, value, "must not be negative")
        return value

    def positive(self, key: str, upper: float | None = None) -> float:
        value = self.number(key)
        if value <= 0:
            raise InputError(self.prefix + key, value, "must be positive")
        if upper is not None and value >= upper:
            raise InputError(self.prefix + key, value, f"must be below {upper}")
        return value

    def interval(self, key: str, scale: float) -> tuple[float, float]:
        lo, hi = self.array(key, (2,), nonnegative=True)
        if not lo < hi:
            raise InputError(self.prefix + key, [lo, hi], "must be [min, max] with min < max")
        return (lo * scale, hi * scale)

    def array(
        self, key: str, shape: tuple[int, ...], default: Any = None, nonnegative: bool = False
    ) -> np.ndarray:
        value = self._get(key, default)
        try:
            arr = np.array(value, dtype=float)
        except (TypeError, ValueError):
            raise InputError(self.prefix + key, value, "must be an array of numbers") from None
        want = (
            tuple(arr.shape[i] if n == -1 else n for i, n in enumerate(shape))
            if (arr.ndim == len(shape))
            else shape
        )
        if arr.shape != want:
            raise InputError(
                self.prefix + key,
                value,
                f"wrong shape {arr.shape}, expected {_shape_text(shape)}",
            )
        if not np.all(np.isfinite(arr)):
            raise InputError(self.prefix + key, value, "must be finite")
        if nonnegative and np.any(arr < 0):
            raise InputError(self.prefix + key, value, "must not be negative")
        return arr


def _shape_text(shape: tuple[int, ...]) -> str:
    return "(" + ", ".join("m" if n == -1 else str(n) for n in shape) + ")"


def _mm(x: np.ndarray) -> Any:
    return np.round(np.asarray(x) / MM, 9).tolist()


def _deg(x: Any) -> Any:
    return np.round(np.asarray(x) / DEG, 9).tolist()


def _leg_dict(leg: LegInertia) -> dict[str, Any]:
    return {
        "cylinder_mass_kg": leg.cylinder_mass,
        "cylinder_com_mm": _mm(leg.cylinder_com),
        "cylinder_inertia_kgm2": leg.cylinder_inertia.tolist(),
        "piston_mass_kg": leg.piston_mass,
        "piston_com_mm": _mm(leg.piston_com),
        "piston_inertia_kgm2": leg.piston_inertia.tolist(),
    }
