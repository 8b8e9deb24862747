"""The rig-TOML table of an EPOS2 driver, checked field by field."""

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from stewart_apc.errors import InputError
from stewart_apc_drivers.epos2.dictionary import (
    TARGET_VELOCITY,
    VELOCITY_MODE_SETTING,
    ObjectSpec,
)

MAXON_VENDOR_ID = 0x000000FB


@dataclass(frozen=True, slots=True)
class OperatingMode:
    """A velocity-commanding mode of operation: its 0x6060 value and its set-point object."""

    name: str
    value: int
    target: ObjectSpec


# EPOS2 Firmware Specification, 0x6060: 3 profile velocity (set point 0x60FF, ramps with
# the profile acceleration), -2 velocity mode (set point 0x206B, no ramp: what the
# redundant leg's outer force loop wants). Position modes (1 profile position, -1
# position) take positions, not velocities, so they are not offered here.
MODES = {
    "velocity": OperatingMode("velocity", -2, VELOCITY_MODE_SETTING),
    "profile_velocity": OperatingMode("profile_velocity", 3, TARGET_VELOCITY),
}


@dataclass(frozen=True, slots=True)
class Epos2Settings:
    """What the CiA 402 logic needs to know about the drive and the leg behind it.

    ``screw_lead`` is leg travel per motor revolution (m, gearing included) and
    ``encoder_counts`` the quadrature counts per motor revolution: together they turn
    the drive's qc and rpm into metres and metres per second.
    """

    node_id: int
    mode: OperatingMode
    screw_lead: float
    encoder_counts: int
    max_velocity: float
    vendor_id: int
    product_code: int | None
    state_timeout: float


def parse_settings(config: Mapping[str, Any], prefix: str) -> Epos2Settings:
    mode = config.get("mode", "velocity")
    if mode not in MODES:
        raise InputError(f"{prefix}.mode", mode, f"must be one of {', '.join(MODES)}")
    product_code = config.get("product_code")
    return Epos2Settings(
        node_id=integer(config, "node_id", prefix, default=1, low=1, high=127),
        mode=MODES[mode],
        screw_lead=positive(config, "screw_lead", prefix),
        encoder_counts=integer(config, "encoder_counts", prefix, low=1),
        max_velocity=positive(config, "max_velocity", prefix),
        vendor_id=integer(config, "vendor_id", prefix, default=MAXON_VENDOR_ID, low=0),
        product_code=None
        if product_code is None
        else integer(config, "product_code", prefix, low=0),
        state_timeout=positive(config, "state_timeout", prefix, default=1.0),
    )


def positive(config: Mapping[str, Any], key: str, prefix: str, default: float | None = None):
    value = _get(config, key, prefix, default)
    if (
        isinstance(value, bool)
        or not isinstance(value, int | float)
        or not (math.isfinite(value) and value > 0)
    ):
        raise InputError(f"{prefix}.{key}", value, "must be a positive finite number")
    return float(value)


def integer(
    config: Mapping[str, Any],
    key: str,
    prefix: str,
    default: int | None = None,
    low: int | None = None,
    high: int | None = None,
) -> int:
    value = _get(config, key, prefix, default)
    if isinstance(value, bool) or not isinstance(value, int):
        raise InputError(f"{prefix}.{key}", value, "must be an integer")
    if (low is not None and value < low) or (high is not None and value > high):
        raise InputError(f"{prefix}.{key}", value, f"must be within [{low}, {high}]")
    return value


def text(config: Mapping[str, Any], key: str, prefix: str, default: str | None = None) -> str:
    value = _get(config, key, prefix, default)
    if not isinstance(value, str) or not value:
        raise InputError(f"{prefix}.{key}", value, "must be a non-empty string")
    return value


def _get(config: Mapping[str, Any], key: str, prefix: str, default):
    if key in config:
        return config[key]
    if default is None:
        raise InputError(f"{prefix}.{key}", None, "is required")
    return default
