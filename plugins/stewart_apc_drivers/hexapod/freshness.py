"""Which telemetry a hexapod client may act on: newest, in order, and recent.

Shared by the UDP and the FPGA transports. A datagram or FIFO record whose sequence does
not advance (serial-number arithmetic, so the 32-bit counter may wrap) is dropped and
counted; past ``reorder_tolerance`` of them the next check raises
:class:`OutOfOrderTelemetry`. Gaps count as lost. The newest telemetry older than
``stale_timeout`` raises :class:`StaleTelemetry`.
"""

import time

from stewart_apc.drivers.faults import DriverFault
from stewart_apc_drivers.hexapod.values import OutOfOrderTelemetry, StaleTelemetry
from stewart_apc_drivers.hexapod.wire import Telemetry


class TelemetryFreshness:
    def __init__(self, name: str, stale_timeout: float, reorder_tolerance: int):
        self.name = name
        self.stale_timeout = stale_timeout
        self.reorder_tolerance = reorder_tolerance
        self.latest: Telemetry | None = None
        self.received = 0.0
        self.taken = self.lost = self.reordered = self.malformed = 0
        self._pending: DriverFault | None = None

    @property
    def counters(self) -> dict[str, int]:
        return {
            "telemetry": self.taken,
            "lost": self.lost,
            "reordered": self.reordered,
            "malformed": self.malformed,
        }

    def take(self, telemetry: Telemetry, received: float) -> None:
        latest = self.latest
        if latest is not None:
            ahead = (telemetry.sequence - latest.sequence) & 0xFFFFFFFF
            if ahead == 0 or ahead >= 2**31:
                self.reordered += 1
                if self.reordered > self.reorder_tolerance:
                    self._hold(
                        OutOfOrderTelemetry(
                            f"{self.name}: telemetry #{telemetry.sequence} arrived after "
                            f"#{latest.sequence} ({self.reordered} out of order, "
                            f"{self.reorder_tolerance} tolerated)"
                        )
                    )
                return
            self.lost += ahead - 1
        self.taken += 1
        self.latest, self.received = telemetry, received

    def reject(self, fault: DriverFault) -> None:
        self.malformed += 1
        self._hold(fault)

    def raise_pending(self) -> None:
        if self._pending is not None:
            fault, self._pending = self._pending, None
            raise fault

    def newest(self) -> Telemetry:
        """The newest telemetry, after any fault held since the last call."""
        self.raise_pending()
        if self.latest is None:
            raise StaleTelemetry(f"{self.name}: no telemetry yet")
        age = time.monotonic() - self.received
        if age > self.stale_timeout:
            raise StaleTelemetry(
                f"{self.name}: newest telemetry (#{self.latest.sequence}) is {age * 1e3:.1f} ms "
                f"old, more than {self.stale_timeout * 1e3:.1f} ms"
            )
        return self.latest

    def _hold(self, fault: DriverFault) -> None:
        # The first fault is the cause; later ones are its consequences.
        if self._pending is None:
            self._pending = fault
