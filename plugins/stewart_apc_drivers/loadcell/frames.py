"""Load-cell frame layouts: six signed counts per frame, ASCII lines or binary records.

``ascii``: six integers separated by ``separator``, ended by ``terminator``
(``"  1203,  -88, ...\\r\\n"``). ``binary``: ``header`` bytes, an optional u8 frame counter,
six counts (``i16`` or ``i32``, ``byte_order``), then a checksum byte over everything after
the header (``sum8``: sum modulo 256; ``xor8``; or ``none``). The MSA-6 streams six
channel counts; which layout and checksum its firmware is set to is configuration.
"""

import re
import struct
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from stewart_apc.drivers.faults import ChecksumError, ProtocolError
from stewart_apc.errors import InputError

CHECKSUMS = ("sum8", "xor8", "none")
COUNT_TYPES = {"i16": "h", "i32": "i"}


@dataclass(frozen=True, slots=True)
class FrameLayout:
    format: str
    separator: str = ","
    terminator: bytes = b"\r\n"
    header: bytes = b"\xa5\x5a"
    counter: bool = True
    count_type: str = "i32"
    byte_order: str = "little"
    checksum: str = "sum8"

    @property
    def record(self) -> struct.Struct:
        order = "<" if self.byte_order == "little" else ">"
        return struct.Struct(
            order + ("B" if self.counter else "") + 6 * COUNT_TYPES[self.count_type]
        )

    @property
    def size(self) -> int:
        """Bytes of one binary frame."""
        return len(self.header) + self.record.size + (self.checksum != "none")


def parse_layout(table: Mapping[str, Any], prefix: str) -> FrameLayout:
    """The ``layout`` table of a rig TOML, checked field by field."""
    kind = table.get("format", "binary")
    if kind == "ascii":
        separator = table.get("separator", ",")
        terminator = table.get("terminator", "\r\n")
        for key, value in (("separator", separator), ("terminator", terminator)):
            if not isinstance(value, str) or not value or re.search(r"[0-9+-]", value):
                raise InputError(
                    f"{prefix}.{key}", value, "must be a non-empty string of no digits or signs"
                )
        return FrameLayout("ascii", separator=separator, terminator=terminator.encode())
    if kind != "binary":
        raise InputError(f"{prefix}.format", kind, "must be ascii or binary")
    header = table.get("header", [0xA5, 0x5A])
    if not (
        isinstance(header, list)
        and header
        and all(isinstance(b, int) and 0 <= b <= 255 for b in header)
    ):
        raise InputError(f"{prefix}.header", header, "must be a non-empty list of bytes (0-255)")
    choices = {
        "count_type": (table.get("count_type", "i32"), tuple(COUNT_TYPES)),
        "byte_order": (table.get("byte_order", "little"), ("little", "big")),
        "checksum": (table.get("checksum", "sum8"), CHECKSUMS),
    }
    for key, (value, options) in choices.items():
        if value not in options:
            raise InputError(f"{prefix}.{key}", value, f"must be one of {', '.join(options)}")
    counter = table.get("counter", True)
    if not isinstance(counter, bool):
        raise InputError(f"{prefix}.counter", counter, "must be true or false")
    return FrameLayout(
        "binary",
        header=bytes(header),
        counter=counter,
        count_type=choices["count_type"][0],
        byte_order=choices["byte_order"][0],
        checksum=choices["checksum"][0],
    )


def checksum(kind: str, data: bytes) -> int:
    if kind == "sum8":
        return sum(data) & 0xFF
    value = 0
    for byte in data:
        value ^= byte
    return value


def encode_frame(layout: FrameLayout, counts: tuple[int, ...], counter: int = 0) -> bytes:
    if layout.format == "ascii":
        text = layout.separator.join(f"{c:8d}" for c in counts)
        return text.encode() + layout.terminator
    fields = ((counter & 0xFF,) if layout.counter else ()) + tuple(counts)
    body = layout.record.pack(*fields)
    tail = bytes((checksum(layout.checksum, body),)) if layout.checksum != "none" else b""
    return layout.header + body + tail


class FrameParser:
    """Incremental parser: :meth:`feed` bytes, get the counts of every whole frame.

    A malformed frame is skipped and counted in :attr:`bad` (resynchronising on the next
    terminator or header); :attr:`last_error` keeps the newest reason as a typed fault.
    """

    def __init__(self, layout: FrameLayout):
        self.layout = layout
        self._buffer = bytearray()
        self.bad = 0
        self.last_error: ProtocolError | ChecksumError | None = None
        limit = 6 * 24 + 8 * len(layout.separator) + len(layout.terminator)
        self._max_line = limit  # a line longer than six counts can be is garbage

    def feed(self, data: bytes) -> list[tuple[int, ...]]:
        self._buffer += data
        if self.layout.format == "ascii":
            return self._lines()
        return self._records()

    def _reject(self, error: ProtocolError | ChecksumError) -> None:
        self.bad += 1
        self.last_error = error

    def _lines(self) -> list[tuple[int, ...]]:
        out = []
        terminator = self.layout.terminator
        while True:
            end = self._buffer.find(terminator)
            if end < 0:
                if len(self._buffer) > self._max_line:
                    self._reject(ProtocolError(f"no {terminator!r} within {self._max_line} bytes"))
                    del self._buffer[:]
                return out
            line = bytes(self._buffer[:end])
            del self._buffer[: end + len(terminator)]
            parts = line.decode("ascii", "replace").split(self.layout.separator)
            try:
                counts = tuple(int(p) for p in parts)
            except ValueError:
                counts = ()
            if len(counts) != 6:
                self._reject(ProtocolError(f"line {line[:40]!r} does not hold six counts"))
                continue
            out.append(counts)

    def _records(self) -> list[tuple[int, ...]]:
        out = []
        layout = self.layout
        header, size, record = layout.header, layout.size, layout.record
        while True:
            start = self._buffer.find(header)
            if start < 0:
                # Keep a possible partial header at the end.
                skipped = len(self._buffer) - (len(header) - 1)
                if skipped > 0:
                    self._reject(ProtocolError(f"{skipped} bytes without a frame header"))
                    del self._buffer[:skipped]
                return out
            if start > 0:
                self._reject(ProtocolError(f"{start} bytes before a frame header"))
                del self._buffer[:start]
            if len(self._buffer) < size:
                return out
            body = bytes(self._buffer[len(header) : len(header) + record.size])
            if (
                layout.checksum != "none"
                and checksum(layout.checksum, body) != self._buffer[size - 1]
            ):
                self._reject(ChecksumError(f"load-cell frame {layout.checksum} mismatch"))
                del self._buffer[:size]
                continue
            del self._buffer[:size]
            fields = record.unpack(body)
            out.append(fields[1:] if layout.counter else fields)
