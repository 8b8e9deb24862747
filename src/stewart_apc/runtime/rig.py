"""A rig TOML: the platform, the controller's settings and one driver table per role.

::

    platform = "paper-inner"      # preset or path
    rate_hz = 100.0               # control loop, 1 to 1000
    [limits]  threshold_N, margin_N: override the platform's backlash threshold and margin
    model = "static"              # dynamics model
    strategy = "interval"         # preload strategy plugin
    [trajectory]  case = "hold" | a load case; set = "optimisation" | "experiment";
                  duration_scale = 1.0
    [force_control]  table = 5 | 6; position_gain = 30.0 (1/s)
    [safe_state]  preload_N (default limits.initial_N); ramp_N_s = 400; timeout_s = 2
    [simulation]  present: start simulated peers and point the drivers at them
    [drivers.hexapod] / [drivers.redundant_leg] / [drivers.load_cell]  driver = "..."

Each driver table goes to :func:`load_driver` as it is; the runtime itself reads only
``cycle_hz`` (the redundant leg's own rate) and ``stale_timeout`` from them.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from stewart_apc.description import Platform, load_platform
from stewart_apc.dynamics import MODELS
from stewart_apc.errors import InputError
from stewart_apc.redundant_leg import TABLE_5, TABLE_6, RedundantLegParams
from stewart_apc.trajectories import EXPERIMENT_CASES, OPTIMISATION_CASES, LoadCase, case_named

ROLES = ("hexapod", "redundant_leg", "load_cell")
CASE_SETS = {"optimisation": OPTIMISATION_CASES, "experiment": EXPERIMENT_CASES}
TABLES = {5: TABLE_5, 6: TABLE_6}


@dataclass(frozen=True)
class Rig:
    platform: Platform
    rate_hz: float
    model: str
    strategy: str
    case: LoadCase | None
    params: RedundantLegParams
    position_gain: float
    safe_preload: float
    safe_ramp: float
    safe_timeout: float
    drivers: dict[str, dict[str, Any]]
    simulation: dict[str, Any] | None
    source: str = ""
    strategy_options: dict[str, Any] = field(default_factory=dict)


def load_rig(path: str | Path) -> Rig:
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise InputError("--config", str(path), "no such rig file") from None
    except tomllib.TOMLDecodeError as error:
        raise InputError("--config", str(path), f"not valid TOML: {error}") from None
    return rig_from_dict(data, str(path))


def rig_from_dict(data: dict[str, Any], source: str = "") -> Rig:
    platform = load_platform(_get(data, "platform", str, "paper-inner"))
    limits = _table(data, "limits")
    if limits:
        # The rig may widen the safe margin (the paper's experiment used f_sm = 20 N where
        # its simulations used 10 N): measurement noise eats into it.
        changes = {}
        for key, name in (("threshold_N", "threshold"), ("margin_N", "margin")):
            if key in limits:
                changes[name] = _number(limits, key, 0.0, "limits.")
        unknown = set(limits) - {"threshold_N", "margin_N"}
        if unknown:
            raise InputError("limits", sorted(unknown), "only threshold_N and margin_N may be set")
        platform = replace(platform, limits=replace(platform.limits, **changes))
    rate = _number(data, "rate_hz", 100.0)
    if not 1.0 <= rate <= 1000.0:
        raise InputError("rate_hz", rate, "must lie in [1, 1000] Hz")
    model = _get(data, "model", str, "static")
    if model not in MODELS:
        raise InputError("model", model, f"unknown dynamics model; models: {', '.join(MODELS)}")
    trajectory = _table(data, "trajectory")
    name = _get(trajectory, "case", str, "hold", "trajectory.")
    case = None
    if name != "hold":
        cases = _get(trajectory, "set", str, "experiment", "trajectory.")
        if cases not in CASE_SETS:
            raise InputError("trajectory.set", cases, f"must be one of {', '.join(CASE_SETS)}")
        case = case_named(name, CASE_SETS[cases])
        scale = _number(trajectory, "duration_scale", 1.0, "trajectory.")
        case = case.scaled(scale) if scale != 1.0 else case
    force = _table(data, "force_control")
    table = _get(force, "table", int, 5, "force_control.")
    if table not in TABLES:
        raise InputError("force_control.table", table, "must be 5 or 6 (the paper's tables)")
    safe = _table(data, "safe_state")
    drivers = _table(data, "drivers")
    for role in ROLES:
        entry = drivers.get(role)
        if not isinstance(entry, dict) or not isinstance(entry.get("driver"), str):
            raise InputError(f"drivers.{role}", entry, 'needs a table with driver = "name"')
    simulation = data.get("simulation")
    if simulation is not None and not isinstance(simulation, dict):
        raise InputError("simulation", simulation, "must be a table")
    return Rig(
        platform=platform,
        rate_hz=rate,
        model=model,
        strategy=_get(data, "strategy", str, "interval"),
        case=case,
        params=TABLES[table],
        position_gain=_number(force, "position_gain", 30.0, "force_control."),
        safe_preload=_number(
            safe, "preload_N", platform.limits.initial, "safe_state.", signed=True
        ),
        safe_ramp=_number(safe, "ramp_N_s", 400.0, "safe_state."),
        safe_timeout=_number(safe, "timeout_s", 2.0, "safe_state."),
        drivers={role: dict(drivers[role]) for role in ROLES},
        simulation=simulation,
        source=source,
        strategy_options=dict(_table(data, "strategy_options")),
    )


def _table(data: dict, key: str) -> dict:
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise InputError(key, value, "must be a table")
    return value


def _get(data: dict, key: str, kind: type, default, prefix: str = ""):
    value = data.get(key, default)
    if not isinstance(value, kind) or isinstance(value, bool):
        raise InputError(prefix + key, value, f"must be a {kind.__name__}")
    return value


def _number(data: dict, key: str, default: float, prefix: str = "", signed: bool = False) -> float:
    value = data.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InputError(prefix + key, value, "must be a finite number")
    if not signed and value <= 0:
        raise InputError(prefix + key, value, "must be positive")
    return float(value)
