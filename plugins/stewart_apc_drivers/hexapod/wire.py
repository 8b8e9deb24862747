"""Hexapod link datagrams: fixed-size, little-endian, versioned, CRC32-checked.

Every datagram is a 20-byte header, a payload whose size the type fixes, and a CRC32
(zlib's, IEEE 802.3) over header and payload::

    magic "HXPL" | version u8 | type u8 | payload length u16 | sequence u32 |
    timestamp u64 (ns, sender's monotonic clock) | payload | crc32 u32

The layout of each payload is in ``docs/hexapod-wire-format.md``; :func:`decode` checks
size, magic, version, type, length and CRC before it builds a message, so a peer never
acts on a datagram it could misread.
"""

import enum
import struct
import zlib
from dataclasses import dataclass

from stewart_apc.drivers.faults import ChecksumError, ProtocolError

MAGIC = b"HXPL"
VERSION = 1
HEADER = struct.Struct("<4sBBHIQ")
CRC = struct.Struct("<I")


class MessageType(enum.IntEnum):
    SETPOINT = 0x01
    TELEMETRY = 0x02
    REQUEST = 0x10
    RESPONSE = 0x11


class SetpointMode(enum.IntEnum):
    LEGS = 0  # six leg lengths (m)
    POSE = 1  # x y z (m), rx ry rz (rad), R = Rz Ry Rx


class ControllerState(enum.IntEnum):
    DISABLED = 0
    ENABLED = 1
    HOLD = 2  # set-points stopped for longer than the hold timeout: legs held, latched
    FAULT = 3


class Command(enum.IntEnum):
    GET_INFO = 1
    SET_LIMITS = 2
    ENABLE = 3
    DISABLE = 4


class Status(enum.IntEnum):
    OK = 0
    UNKNOWN_COMMAND = 1
    BAD_ARGUMENT = 2
    REFUSED = 3


# Telemetry fault bits: one amplifier fault per leg in bits 0-5, then controller faults.
AMPLIFIER_FAULT_MASK = 0x003F
FOLLOWING_ERROR = 1 << 8
STROKE_LIMIT = 1 << 9
HEARTBEAT_LOST = 1 << 10
FAULT_NAMES = {
    **{1 << leg: f"leg {leg + 1} amplifier fault" for leg in range(6)},
    FOLLOWING_ERROR: "following error",
    STROKE_LIMIT: "stroke limit",
    HEARTBEAT_LOST: "heartbeat lost",
}


def describe_faults(bits: int) -> str:
    names = [name for bit, name in FAULT_NAMES.items() if bits & bit]
    unknown = bits & ~sum(FAULT_NAMES)
    if unknown:
        names.append(f"unknown bits 0x{unknown:04X}")
    return ", ".join(names) or "none"


@dataclass(frozen=True, slots=True)
class Setpoint:
    """Client to controller, every cycle: six leg lengths or a pose, and the heartbeat.

    ``enable`` false asks the controller to hold where it is, whatever the values say.
    """

    heartbeat: int
    mode: SetpointMode
    enable: bool
    values: tuple[float, ...]


@dataclass(frozen=True, slots=True)
class Telemetry:
    """Controller to client, every controller cycle.

    ``leg_lengths`` (m), ``wrench`` the six-axis wrench the controller samples (N, N m),
    ``load_stud`` the redundant leg's force (N, compression positive), ``heartbeat_echo``
    the last set-point heartbeat the controller took, ``fault_bits`` as
    :data:`FAULT_NAMES`. ``sequence`` and ``timestamp`` come from the header.
    """

    sequence: int
    timestamp: int
    heartbeat_echo: int
    state: ControllerState
    fault_bits: int
    leg_lengths: tuple[float, ...]
    wrench: tuple[float, ...]
    load_stud: float


@dataclass(frozen=True, slots=True)
class Request:
    """A configuration request; ``command`` is a :class:`Command` value (kept as an integer
    so that a peer can answer an unknown one); ``args`` are eight f64 whose meaning the
    command fixes."""

    request_id: int
    command: int
    args: tuple[float, ...] = (0.0,) * 8


@dataclass(frozen=True, slots=True)
class Response:
    """The answer to the request with the same ``request_id``."""

    request_id: int
    command: int
    status: Status
    values: tuple[float, ...] = (0.0,) * 8


@dataclass(frozen=True, slots=True)
class Datagram:
    """A decoded datagram: its header fields and the message it carries."""

    sequence: int
    timestamp: int
    message: Setpoint | Telemetry | Request | Response


_PAYLOADS = {
    MessageType.SETPOINT: struct.Struct("<IBB2x6d"),
    MessageType.TELEMETRY: struct.Struct("<IBxH6d6dd"),
    MessageType.REQUEST: struct.Struct("<IH2x8d"),
    MessageType.RESPONSE: struct.Struct("<IHH8d"),
}
SIZES = {kind: HEADER.size + payload.size + CRC.size for kind, payload in _PAYLOADS.items()}
MAX_SIZE = max(SIZES.values())


def encode(
    message: Setpoint | Telemetry | Request | Response, sequence: int, timestamp: int
) -> bytes:
    """The datagram carrying ``message``; sequence and timestamp wrap to their widths."""
    if isinstance(message, Setpoint):
        kind = MessageType.SETPOINT
        fields = (message.heartbeat & 0xFFFFFFFF, message.mode, message.enable, *message.values)
    elif isinstance(message, Telemetry):
        kind = MessageType.TELEMETRY
        fields = (
            message.heartbeat_echo & 0xFFFFFFFF,
            message.state,
            message.fault_bits,
            *message.leg_lengths,
            *message.wrench,
            message.load_stud,
        )
    elif isinstance(message, Request):
        kind = MessageType.REQUEST
        fields = (message.request_id, message.command, *message.args)
    else:
        kind = MessageType.RESPONSE
        fields = (message.request_id, message.command, message.status, *message.values)
    payload = _PAYLOADS[kind]
    body = HEADER.pack(
        MAGIC, VERSION, kind, payload.size, sequence & 0xFFFFFFFF, timestamp & (2**64 - 1)
    ) + payload.pack(*fields)
    return body + CRC.pack(zlib.crc32(body))


def decode(data: bytes) -> Datagram:
    """Check and decode one datagram; a malformed one raises ProtocolError or ChecksumError."""
    if len(data) < HEADER.size + CRC.size:
        raise ProtocolError(f"datagram of {len(data)} bytes is shorter than header and CRC")
    magic, version, kind, length, sequence, timestamp = HEADER.unpack_from(data)
    if magic != MAGIC:
        raise ProtocolError(f"magic {magic!r}, expected {MAGIC!r}")
    if version != VERSION:
        raise ProtocolError(f"protocol version {version}, this client speaks {VERSION}")
    try:
        kind = MessageType(kind)
    except ValueError:
        raise ProtocolError(f"unknown message type 0x{kind:02X}") from None
    payload = _PAYLOADS[kind]
    if length != payload.size or len(data) != SIZES[kind]:
        raise ProtocolError(
            f"{kind.name} of {len(data)} bytes with payload length {length}, expected "
            f"{SIZES[kind]} bytes with {payload.size}"
        )
    (crc,) = CRC.unpack_from(data, len(data) - CRC.size)
    if zlib.crc32(data[: -CRC.size]) != crc:
        raise ChecksumError(f"{kind.name} #{sequence}: CRC32 mismatch")
    fields = payload.unpack_from(data, HEADER.size)
    try:
        message = _message(kind, fields, sequence, timestamp)
    except ValueError as error:
        raise ProtocolError(f"{kind.name} #{sequence}: {error}") from None
    return Datagram(sequence, timestamp, message)


def _message(
    kind: MessageType, f: tuple, sequence: int, timestamp: int
) -> Setpoint | Telemetry | Request | Response:
    if kind is MessageType.SETPOINT:
        if f[2] not in (0, 1):
            raise ValueError(f"enable flag {f[2]} is neither 0 nor 1")
        return Setpoint(f[0], SetpointMode(f[1]), bool(f[2]), f[3:9])
    if kind is MessageType.TELEMETRY:
        return Telemetry(
            sequence, timestamp, f[0], ControllerState(f[1]), f[2], f[3:9], f[9:15], f[15]
        )
    if kind is MessageType.REQUEST:
        return Request(f[0], f[1], f[2:10])
    return Response(f[0], f[1], Status(f[2]), f[3:11])
