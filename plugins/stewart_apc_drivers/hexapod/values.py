"""Frozen values that cross the hexapod driver boundary, and its typed faults."""

from dataclasses import dataclass

from stewart_apc.drivers.faults import CommunicationTimeout, DriveDisabled, ProtocolError


@dataclass(frozen=True, slots=True)
class LegLengthCommand:
    """Six leg-length set-points (m), legs 1-6."""

    lengths: tuple[float, ...]


@dataclass(frozen=True, slots=True)
class PoseCommand:
    """A platform pose set-point: x y z (m), rx ry rz (rad), ``R = Rz Ry Rx``."""

    pose: tuple[float, ...]


@dataclass(frozen=True, slots=True)
class ControllerInfo:
    """What GET_INFO reports: identity, firmware, protocol and the controller's cycle."""

    vendor_id: int
    product_code: int
    serial_number: int
    firmware: int
    protocol: int
    cycle_hz: float


class StaleTelemetry(CommunicationTimeout):
    """No telemetry arrived within the stale timeout: the reading would be old news."""


class OutOfOrderTelemetry(ProtocolError):
    """Telemetry arrived older than telemetry already taken, more often than tolerated."""


class ControllerHold(DriveDisabled):
    """The controller left the enabled state (it held the legs, or it was disabled)."""
