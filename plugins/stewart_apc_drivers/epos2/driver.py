"""The EPOS2 redundant-leg drivers: the lifecycle around :class:`.device.Epos2Device`.

``epos2_rs232`` and ``epos2_canopen`` differ only in the link they open. Commands are
leg velocities (:class:`VelocityCommand`, m/s); the watchdog's safe value is zero
velocity, sent through the same command path.
"""

from abc import abstractmethod
from collections.abc import Mapping
from typing import Any

from stewart_apc.drivers.base import Driver, LifecycleState
from stewart_apc.drivers.faults import DriveDisabled
from stewart_apc.drivers.values import ActuatorState, VelocityCommand
from stewart_apc_drivers.epos2.can import CanopenLink
from stewart_apc_drivers.epos2.device import Cia402State, Epos2Device, Epos2Link
from stewart_apc_drivers.epos2.rs232 import Rs232Link
from stewart_apc_drivers.epos2.settings import integer, parse_settings, positive, text


class Epos2Driver(Driver[ActuatorState, VelocityCommand]):
    """An EPOS2 in a velocity mode driving the redundant leg."""

    def __init__(self, config: Mapping[str, Any]):
        super().__init__(config)
        self.settings = parse_settings(config, self.name)
        self._device: Epos2Device | None = None

    @abstractmethod
    def _open_link(self) -> Epos2Link:
        """Open the transport to the drive."""

    def clear_fault(self) -> None:
        """Acknowledge a drive fault (controlword bit 7 edge); only while inactive."""
        with self._lock:
            self._require("clear_fault", {LifecycleState.INACTIVE})
            self._device.reset_fault()

    def quick_stop(self) -> None:
        """Brake the leg on the drive's quick-stop ramp; deactivate() afterwards."""
        with self._lock:
            self._require("quick_stop", {LifecycleState.INACTIVE, LifecycleState.ACTIVE})
            self._device.quick_stop()

    def _on_configure(self) -> None:
        link = self._open_link()
        try:
            device = Epos2Device(link, self.settings)
            device.check_identity()
        except BaseException:
            link.close()
            raise
        self._device = device

    def _on_activate(self) -> None:
        self._device.enable()

    def _on_read(self) -> ActuatorState:
        state = self._device.actuator_state()
        if (
            self._state is LifecycleState.ACTIVE
            and state.state != Cia402State.OPERATION_ENABLED.value
        ):
            raise DriveDisabled(f"{self.name}: drive left operation enabled; it is {state.state!r}")
        return state

    def _on_write(self, command: VelocityCommand) -> None:
        self._device.command_velocity(command.velocity)

    def _safe_command(self) -> VelocityCommand:
        return VelocityCommand(0.0)

    def _on_deactivate(self) -> None:
        self._device.disable()

    def _on_close(self) -> None:
        self._device.link.close()


class Epos2Rs232Driver(Epos2Driver):
    """EPOS2 on a serial port: ``port``, ``baudrate`` (115200), ``timeout`` (s), ``retries``."""

    name = "epos2_rs232"

    def __init__(self, config: Mapping[str, Any]):
        super().__init__(config)
        self._port = text(config, "port", self.name)
        self._baudrate = integer(config, "baudrate", self.name, default=115200, low=1)
        self._timeout = positive(config, "timeout", self.name, default=0.5)
        self._retries = integer(config, "retries", self.name, default=2, low=0, high=10)

    def _open_link(self) -> Rs232Link:
        return Rs232Link(
            self._port,
            self._baudrate,
            self.settings.node_id,
            self._timeout,
            self._retries,
            self.settings.mode.target,
        )


class Epos2CanopenDriver(Epos2Driver):
    """EPOS2 on CAN: ``interface`` ("socketcan"), ``channel``, ``bitrate``, SDO/PDO timeouts."""

    name = "epos2_canopen"

    def __init__(self, config: Mapping[str, Any]):
        super().__init__(config)
        self._interface = text(config, "interface", self.name, default="socketcan")
        self._channel = text(config, "channel", self.name)
        self._bitrate = integer(config, "bitrate", self.name, default=1_000_000, low=1)
        self._sdo_timeout = positive(config, "sdo_timeout", self.name, default=0.5)
        self._feedback_timeout = positive(config, "feedback_timeout", self.name, default=0.1)

    def _open_link(self) -> CanopenLink:
        return CanopenLink(
            self._interface,
            self._channel,
            self._bitrate,
            self.settings.node_id,
            self._sdo_timeout,
            self._feedback_timeout,
            self.settings.mode.target,
        )

    def _on_configure(self) -> None:
        super()._on_configure()
        # Map the PDOs only once the identity check says this is the drive we expect.
        try:
            self._device.link.map_pdos()
        except BaseException:
            self._device.link.close()
            raise
