"""``hexapod_udp``: the real-time hexapod controller over the UDP link of :mod:`.wire`.

Each cycle the runtime reads the newest telemetry and writes one set-point; the set-point's
heartbeat tells the controller the client is alive (it holds the legs when set-points stop
for longer than ``hold_timeout_ms``), and the client refuses telemetry that is stale
(nothing within ``stale_timeout``), out of order, or malformed. The watchdog's safe value
holds the legs at their last measured lengths.
"""

import math
import time
from collections.abc import Mapping
from typing import Any

from stewart_apc.drivers.base import Driver, LifecycleState
from stewart_apc.drivers.faults import (
    DeviceFault,
    DriveDisabled,
    IdentityMismatch,
    ProtocolError,
)
from stewart_apc.errors import InputError
from stewart_apc_drivers.epos2.settings import integer, positive, text
from stewart_apc_drivers.hexapod.freshness import TelemetryFreshness
from stewart_apc_drivers.hexapod.link import UdpLink
from stewart_apc_drivers.hexapod.values import (
    ControllerHold,
    ControllerInfo,
    LegLengthCommand,
    PoseCommand,
    StaleTelemetry,
)
from stewart_apc_drivers.hexapod.wire import (
    AMPLIFIER_FAULT_MASK,
    FOLLOWING_ERROR,
    STROKE_LIMIT,
    VERSION,
    Command,
    ControllerState,
    Setpoint,
    SetpointMode,
    Status,
    Telemetry,
    describe_faults,
)

VENDOR_ID = 0x53545750  # "STWP": the simulator's and the reference firmware's vendor
FAULTS = AMPLIFIER_FAULT_MASK | FOLLOWING_ERROR | STROKE_LIMIT


def identity_config(config: Mapping[str, Any], name: str) -> tuple[int, int | None]:
    """The expected ``vendor_id`` (default :data:`VENDOR_ID`) and ``product_code`` (``None``:
    any) of ``config``."""
    vendor_id = integer(config, "vendor_id", name, default=VENDOR_ID, low=0)
    if "product_code" not in config:
        return vendor_id, None
    return vendor_id, integer(config, "product_code", name, low=0)


def checked_telemetry(telemetry: Telemetry, name: str, active: bool) -> Telemetry:
    """``telemetry``, unless it reports a fault (:class:`DeviceFault`) or, while the driver
    is ``active``, a controller that is not enabled (:class:`ControllerHold`)."""
    if telemetry.fault_bits & FAULTS:
        raise DeviceFault(
            telemetry.fault_bits,
            describe_faults(telemetry.fault_bits),
            int(telemetry.state),
            (),
        )
    if active and telemetry.state is not ControllerState.ENABLED:
        raise ControllerHold(
            f"{name}: controller is {telemetry.state.name} "
            f"({describe_faults(telemetry.fault_bits)})"
        )
    return telemetry


class HexapodUdpDriver(Driver[Telemetry, LegLengthCommand | PoseCommand]):
    """The hexapod controller: ``host``, ``port``; see ``docs/hexapod-wire-format.md``.

    Optional: ``timeout`` (s, per request, 0.2), ``retries`` (2), ``stale_timeout``
    (s, 0.05), ``reorder_tolerance`` (out-of-order telemetry datagrams tolerated, 0),
    ``vendor_id``, ``product_code``, ``stroke_mm`` ([min, max] leg lengths),
    ``max_speed_mm_s`` (50), ``hold_timeout_ms`` (50).
    """

    name = "hexapod_udp"

    def __init__(self, config: Mapping[str, Any]):
        super().__init__(config)
        self._host = text(config, "host", self.name, default="127.0.0.1")
        self._port = integer(config, "port", self.name, low=1, high=65535)
        self._timeout = positive(config, "timeout", self.name, default=0.2)
        self._retries = integer(config, "retries", self.name, default=2, low=0, high=10)
        self._stale_timeout = positive(config, "stale_timeout", self.name, default=0.05)
        self._reorder_tolerance = integer(config, "reorder_tolerance", self.name, default=0, low=0)
        self._vendor_id, self._product_code = identity_config(config, self.name)
        self._stroke = _stroke(config.get("stroke_mm"), f"{self.name}.stroke_mm")
        self._max_speed = positive(config, "max_speed_mm_s", self.name, default=50.0) * 1e-3
        self._hold_timeout = positive(config, "hold_timeout_ms", self.name, default=50.0) * 1e-3
        self._link: UdpLink | None = None
        self.info: ControllerInfo | None = None
        self._fresh = TelemetryFreshness(self.name, self._stale_timeout, self._reorder_tolerance)
        self._heartbeat = 0

    @property
    def counters(self) -> dict[str, int]:
        """Telemetry taken, lost (sequence gaps), reordered and malformed since configure."""
        return self._fresh.counters

    def _on_configure(self) -> None:
        self._fresh = TelemetryFreshness(self.name, self._stale_timeout, self._reorder_tolerance)
        self._heartbeat = 0
        link = UdpLink(
            self._host,
            self._port,
            self._timeout,
            self._retries,
            self._fresh.take,
            self._fresh.reject,
        )
        try:
            self.info = self._identify(link)
            self._check(link.request(Command.SET_LIMITS, self._limits_args()), "SET_LIMITS")
            self._link = link
            self._await_telemetry()
        except BaseException:
            self._link = None
            link.close()
            raise

    def _on_activate(self) -> None:
        self._check(self._link.request(Command.ENABLE), "ENABLE")
        deadline = time.monotonic() + self._timeout * (self._retries + 1)
        while True:
            telemetry = self._newest()
            if telemetry.state is ControllerState.ENABLED:
                break
            if time.monotonic() > deadline:
                raise DriveDisabled(
                    f"{self.name}: controller did not report enabled; it is {telemetry.state.name}"
                )
            self._link.wait_readable(self._stale_timeout)
        self._on_write(self._safe_command())

    def _on_read(self) -> Telemetry:
        return checked_telemetry(self._newest(), self.name, self._state is LifecycleState.ACTIVE)

    def _on_write(self, command: LegLengthCommand | PoseCommand) -> None:
        if isinstance(command, LegLengthCommand):
            mode, values = SetpointMode.LEGS, command.lengths
        else:
            mode, values = SetpointMode.POSE, command.pose
        if len(values) != 6 or not all(math.isfinite(v) for v in values):
            raise InputError("command", values, "expected six finite numbers")
        self._heartbeat += 1
        self._link.send(Setpoint(self._heartbeat, mode, True, tuple(values)))

    def _safe_command(self) -> LegLengthCommand:
        return LegLengthCommand(self._fresh.latest.leg_lengths)

    def _on_deactivate(self) -> None:
        self._heartbeat += 1
        self._link.send(
            Setpoint(self._heartbeat, SetpointMode.LEGS, False, self._fresh.latest.leg_lengths)
        )
        self._check(self._link.request(Command.DISABLE), "DISABLE")

    def _on_close(self) -> None:
        self._link.close()

    def _identify(self, link: UdpLink) -> ControllerInfo:
        response = self._check(link.request(Command.GET_INFO), "GET_INFO")
        v = response.values
        info = ControllerInfo(int(v[0]), int(v[1]), int(v[2]), int(v[3]), int(v[4]), v[5])
        if info.protocol != VERSION:
            raise IdentityMismatch("hexapod protocol version", VERSION, info.protocol)
        if info.vendor_id != self._vendor_id:
            raise IdentityMismatch("hexapod vendor ID", self._vendor_id, info.vendor_id)
        if self._product_code is not None and info.product_code != self._product_code:
            raise IdentityMismatch("hexapod product code", self._product_code, info.product_code)
        return info

    def _limits_args(self) -> tuple[float, ...]:
        lo, hi = self._stroke if self._stroke else (0.0, 0.0)
        return (lo, hi, self._max_speed, self._hold_timeout, 0.0, 0.0, 0.0, 0.0)

    def _check(self, response, what: str):
        if response.status is not Status.OK:
            raise ProtocolError(f"{self.name}: controller refused {what}: {response.status.name}")
        return response

    def _await_telemetry(self) -> None:
        window = self._timeout * (self._retries + 1)
        deadline = time.monotonic() + window
        while self._fresh.latest is None:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise StaleTelemetry(f"{self.name}: no telemetry within {window} s of configuring")
            self._link.wait_readable(remaining)
            self._link.drain()
            self._fresh.raise_pending()

    def _newest(self) -> Telemetry:
        self._link.drain()
        return self._fresh.newest()


def _stroke(value: Any, field: str) -> tuple[float, float] | None:
    if value is None:
        return None
    if (
        not isinstance(value, list | tuple)
        or len(value) != 2
        or not all(isinstance(v, int | float) and math.isfinite(v) for v in value)
        or not 0 < value[0] < value[1]
    ):
        raise InputError(field, value, "expected [min, max] leg lengths in mm, 0 < min < max")
    return value[0] * 1e-3, value[1] * 1e-3
