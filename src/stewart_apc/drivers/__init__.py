"""Hardware drivers: one lifecycle, typed faults, a watchdog on every command path.

Drivers are plugins found by name (:func:`available_drivers`, :func:`load_driver`); see
``docs/drivers.md`` for the lifecycle and for writing one.
"""

from stewart_apc.drivers.base import Driver, IllegalTransition, LifecycleState
from stewart_apc.drivers.faults import (
    ChecksumError,
    CommunicationTimeout,
    ConnectionLost,
    DeviceFault,
    DriveDisabled,
    DriverFault,
    FrameRejected,
    IdentityMismatch,
    ObjectAccessError,
    ProtocolError,
    WatchdogExpired,
)
from stewart_apc.drivers.registry import available_drivers, load_driver
from stewart_apc.drivers.values import ActuatorState, VelocityCommand

__all__ = [
    "ActuatorState",
    "ChecksumError",
    "CommunicationTimeout",
    "ConnectionLost",
    "DeviceFault",
    "DriveDisabled",
    "Driver",
    "DriverFault",
    "FrameRejected",
    "IdentityMismatch",
    "IllegalTransition",
    "LifecycleState",
    "ObjectAccessError",
    "ProtocolError",
    "VelocityCommand",
    "WatchdogExpired",
    "available_drivers",
    "load_driver",
]
