"""Typed driver faults: everything a driver can raise while talking to hardware.

The runtime catches :class:`DriverFault` as one family and goes to its safe state; the
subclasses let it (and a test) tell a dead cable from a drive that tripped.
"""


class DriverFault(RuntimeError):
    """A driver could not do what was asked of the hardware."""


class CommunicationTimeout(DriverFault):
    """The peer did not answer within the configured time (after any retries)."""


class ConnectionLost(DriverFault):
    """The link itself went away: port closed, device unplugged, bus shut down."""


class ChecksumError(DriverFault):
    """A frame arrived with a checksum that does not match its contents."""


class ProtocolError(DriverFault):
    """Bytes arrived that the protocol does not allow here (length, opcode, handshake)."""


class FrameRejected(ProtocolError):
    """The peer refused a frame (EPOS2 RS232: answered 'F' instead of 'O')."""


class ObjectAccessError(DriverFault):
    """The device refused to read or write one object; ``code`` is the abort code."""

    def __init__(self, index: int, subindex: int, code: int, description: str):
        self.index = index
        self.subindex = subindex
        self.code = code
        self.description = description
        super().__init__(f"object 0x{index:04X}:{subindex:02X}: 0x{code:08X} {description}")


class DeviceFault(DriverFault):
    """The drive reports a fault; ``code`` is its error code, ``history`` the newest first."""

    def __init__(self, code: int, description: str, error_register: int, history: tuple[int, ...]):
        self.code = code
        self.description = description
        self.error_register = error_register
        self.history = history
        super().__init__(
            f"device fault 0x{code:04X} {description} (error register 0x{error_register:02X})"
        )


class DriveDisabled(DriverFault):
    """The drive left its operating state without a fault (quick stop, external disable)."""


class WatchdogExpired(DriverFault):
    """Commands stopped arriving; the driver has already commanded its safe value."""


class IdentityMismatch(DriverFault):
    """The device on the link is not the one the configuration names."""

    def __init__(self, field: str, expected: int, actual: int):
        self.field = field
        self.expected = expected
        self.actual = actual
        super().__init__(f"{field}: expected 0x{expected:08X}, device reports 0x{actual:08X}")
