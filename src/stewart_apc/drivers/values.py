"""Frozen values that cross the driver boundary once per cycle."""

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class VelocityCommand:
    """Commanded actuator velocity in m/s (leg extension positive)."""

    velocity: float


@dataclass(frozen=True, slots=True)
class LegLengthCommand:
    """Six leg-length set-points (m), legs 1-6: what the runtime sends a hexapod controller."""

    lengths: tuple[float, ...]


@dataclass(frozen=True, slots=True)
class ActuatorState:
    """One reading of an actuator.

    ``time`` is ``time.monotonic()`` when the reading arrived; ``position`` (m) and
    ``velocity`` (m/s) are along the leg; ``status`` is the raw device status word and
    ``state`` its decoded name, kept for logs and fault diagnosis.
    """

    time: float
    position: float
    velocity: float
    status: int
    state: str
