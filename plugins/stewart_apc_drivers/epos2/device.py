"""CiA 402 drive logic of the EPOS2, shared by the RS232 and the CANopen transport.

The drive is stepped through the CiA 402 state machine with the controlword 0x6040 and
watched through the statusword 0x6041 (EPOS2 Firmware Specification, "Device control"):

    switch on disabled --shutdown 0x06--> ready to switch on --switch on 0x07-->
    switched on --enable operation 0x0F--> operation enabled

``disable voltage`` 0x00 and ``quick stop`` 0x02 leave it; a fault is acknowledged by a
rising edge of controlword bit 7 (0x00 then 0x80). Set points go to the object of the
configured mode; position (qc) and velocity (rpm) come back from 0x6064 and 0x606C.
"""

import enum
import math
import time
from dataclasses import dataclass
from typing import Protocol

from stewart_apc.drivers.faults import (
    DeviceFault,
    DriveDisabled,
    IdentityMismatch,
    ProtocolError,
)
from stewart_apc.drivers.values import ActuatorState
from stewart_apc.errors import InputError
from stewart_apc_drivers.epos2.codes import describe_device_error
from stewart_apc_drivers.epos2.dictionary import (
    CONTROLWORD,
    DEVICE_TYPE,
    ERROR_CODE,
    ERROR_HISTORY_COUNT,
    ERROR_HISTORY_DEPTH,
    ERROR_REGISTER,
    MODES_OF_OPERATION,
    MODES_OF_OPERATION_DISPLAY,
    PRODUCT_CODE,
    STATUSWORD,
    VENDOR_ID,
    ObjectSpec,
    error_history,
)
from stewart_apc_drivers.epos2.settings import Epos2Settings

SHUTDOWN = 0x0006
SWITCH_ON = 0x0007
ENABLE_OPERATION = 0x000F
DISABLE_VOLTAGE = 0x0000
QUICK_STOP = 0x0002
FAULT_RESET = 0x0080

CIA402_PROFILE = 402  # low word of the device type 0x1000
POLL_INTERVAL = 0.002  # s between statusword polls while a transition settles


class Cia402State(enum.Enum):
    NOT_READY_TO_SWITCH_ON = "not ready to switch on"
    SWITCH_ON_DISABLED = "switch on disabled"
    READY_TO_SWITCH_ON = "ready to switch on"
    SWITCHED_ON = "switched on"
    OPERATION_ENABLED = "operation enabled"
    QUICK_STOP_ACTIVE = "quick stop active"
    FAULT_REACTION_ACTIVE = "fault reaction active"
    FAULT = "fault"

    @classmethod
    def from_statusword(cls, statusword: int) -> "Cia402State":
        """Decode bits 0-3, 5 and 6 of the statusword (CiA 402 table of device states)."""
        for mask, value, state in _STATE_PATTERNS:
            if statusword & mask == value:
                return state
        raise ProtocolError(f"statusword 0x{statusword:04X} encodes no CiA 402 state")


_STATE_PATTERNS = (
    (0x4F, 0x00, Cia402State.NOT_READY_TO_SWITCH_ON),
    (0x4F, 0x40, Cia402State.SWITCH_ON_DISABLED),
    (0x6F, 0x21, Cia402State.READY_TO_SWITCH_ON),
    (0x6F, 0x23, Cia402State.SWITCHED_ON),
    (0x6F, 0x27, Cia402State.OPERATION_ENABLED),
    (0x6F, 0x07, Cia402State.QUICK_STOP_ACTIVE),
    (0x4F, 0x0F, Cia402State.FAULT_REACTION_ACTIVE),
    (0x4F, 0x08, Cia402State.FAULT),
)


@dataclass(frozen=True, slots=True)
class Feedback:
    """One cyclic reading in drive units: statusword, position (qc), velocity (rpm)."""

    statusword: int
    position: int
    velocity: int


class Epos2Link(Protocol):
    """What the drive logic needs from a transport."""

    def upload(self, index: int, subindex: int) -> bytes: ...

    def download(self, index: int, subindex: int, data: bytes) -> None: ...

    def send_target(self, value: int) -> None: ...

    def receive_feedback(self) -> Feedback: ...

    def close(self) -> None: ...


class Epos2Device:
    """One EPOS2 behind a link: identity, state machine, set points and faults."""

    def __init__(self, link: Epos2Link, settings: Epos2Settings):
        self.link = link
        self.settings = settings

    def read(self, spec: ObjectSpec) -> int:
        return spec.decode(self.link.upload(spec.index, spec.subindex))

    def write(self, spec: ObjectSpec, value: int) -> None:
        self.link.download(spec.index, spec.subindex, spec.encode(value))

    def check_identity(self) -> None:
        """Device type must be a CiA 402 drive, vendor (and product if given) as configured."""
        profile = self.read(DEVICE_TYPE) & 0xFFFF
        if profile != CIA402_PROFILE:
            raise IdentityMismatch("device type (0x1000) profile", CIA402_PROFILE, profile)
        vendor = self.read(VENDOR_ID)
        if vendor != self.settings.vendor_id:
            raise IdentityMismatch("vendor ID (0x1018:01)", self.settings.vendor_id, vendor)
        if self.settings.product_code is not None:
            product = self.read(PRODUCT_CODE)
            if product != self.settings.product_code:
                raise IdentityMismatch(
                    "product code (0x1018:02)", self.settings.product_code, product
                )

    def state(self) -> Cia402State:
        return Cia402State.from_statusword(self.read(STATUSWORD))

    def enable(self) -> None:
        """Select the mode, zero the set point and walk the state machine to operation."""
        if self.state() in (Cia402State.FAULT, Cia402State.FAULT_REACTION_ACTIVE):
            raise self.fault()
        mode = self.settings.mode
        self.write(MODES_OF_OPERATION, mode.value)
        shown = self.read(MODES_OF_OPERATION_DISPLAY)
        if shown != mode.value:
            raise DriveDisabled(f"mode {mode.name} ({mode.value}) requested, drive shows {shown}")
        self.link.send_target(0)
        self.write(CONTROLWORD, SHUTDOWN)
        self._wait_for(Cia402State.READY_TO_SWITCH_ON)
        self.write(CONTROLWORD, SWITCH_ON)
        self._wait_for(Cia402State.SWITCHED_ON)
        self.write(CONTROLWORD, ENABLE_OPERATION)
        self._wait_for(Cia402State.OPERATION_ENABLED)

    def disable(self) -> None:
        """Zero the set point, then shut down (power stage off, ready to switch on).

        A drive in fault has its power stage off already; it stays in fault until
        :meth:`reset_fault`, so there is nothing more to do.
        """
        self.link.send_target(0)
        if self.state() in (Cia402State.FAULT, Cia402State.FAULT_REACTION_ACTIVE):
            return
        self.write(CONTROLWORD, SHUTDOWN)
        self._wait_for(Cia402State.READY_TO_SWITCH_ON)

    def quick_stop(self) -> None:
        """Brake on the quick-stop ramp and hold in quick stop active."""
        self.write(CONTROLWORD, QUICK_STOP)

    def reset_fault(self) -> None:
        """Acknowledge a fault with a 0 -> 1 edge of bit 7; the drive must then leave it."""
        self.write(CONTROLWORD, DISABLE_VOLTAGE)
        self.write(CONTROLWORD, FAULT_RESET)
        self._wait_for(Cia402State.SWITCH_ON_DISABLED)

    def command_velocity(self, velocity: float) -> None:
        """Send a leg velocity (m/s) as a motor speed set point (rpm)."""
        limit = self.settings.max_velocity
        if not (math.isfinite(velocity) and abs(velocity) <= limit):
            raise InputError(
                "command.velocity", velocity, f"must be finite and within ±{limit} m/s"
            )
        self.link.send_target(round(velocity / self.settings.screw_lead * 60.0))

    def actuator_state(self) -> ActuatorState:
        """One cyclic reading in SI units; a fault bit raises DeviceFault with its details."""
        feedback = self.link.receive_feedback()
        state = Cia402State.from_statusword(feedback.statusword)
        if state in (Cia402State.FAULT, Cia402State.FAULT_REACTION_ACTIVE):
            raise self.fault()
        lead = self.settings.screw_lead
        return ActuatorState(
            time=time.monotonic(),
            position=feedback.position / self.settings.encoder_counts * lead,
            velocity=feedback.velocity / 60.0 * lead,
            status=feedback.statusword,
            state=state.value,
        )

    def fault(self) -> DeviceFault:
        """The drive's error code, error register and error history, decoded."""
        code = self.read(ERROR_CODE)
        register = self.read(ERROR_REGISTER)
        count = min(self.read(ERROR_HISTORY_COUNT), ERROR_HISTORY_DEPTH)
        history = tuple(self.read(error_history(entry)) & 0xFFFF for entry in range(1, count + 1))
        return DeviceFault(code, describe_device_error(code), register, history)

    def _wait_for(self, target: Cia402State) -> None:
        deadline = time.monotonic() + self.settings.state_timeout
        while True:
            state = self.state()
            if state is target:
                return
            if state in (Cia402State.FAULT, Cia402State.FAULT_REACTION_ACTIVE):
                raise self.fault()
            if time.monotonic() > deadline:
                raise DriveDisabled(
                    f"drive did not reach {target.value!r} within "
                    f"{self.settings.state_timeout} s; it is {state.value!r}"
                )
            time.sleep(POLL_INTERVAL)
