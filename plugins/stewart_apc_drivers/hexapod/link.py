"""The client end of the hexapod UDP link: datagrams out, datagrams in, requests answered.

The socket is connected to the controller's address, so the kernel drops datagrams from
anyone else and reports a closed port (ICMP port unreachable) as ``ConnectionRefusedError``
on the next call, which becomes :class:`ConnectionLost`.
"""

import select
import socket
import time
from collections.abc import Callable

from stewart_apc.drivers.faults import CommunicationTimeout, ConnectionLost, DriverFault
from stewart_apc_drivers.hexapod.wire import (
    MAX_SIZE,
    Command,
    Datagram,
    Request,
    Response,
    Setpoint,
    Telemetry,
    decode,
    encode,
)


class UdpLink:
    """One UDP socket to the controller; ``on_telemetry`` takes every telemetry datagram
    as it is drained, ``on_bad`` every malformed one (the caller decides what is fatal)."""

    def __init__(
        self,
        host: str,
        port: int,
        timeout: float,
        retries: int,
        on_telemetry: Callable[[Telemetry, float], None],
        on_bad: Callable[[DriverFault], None],
    ):
        self._peer = (host, port)
        self._timeout = timeout
        self._retries = retries
        self._on_telemetry = on_telemetry
        self._on_bad = on_bad
        self._sequence = 0
        self._request_id = 0
        try:
            self._socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self._socket.connect(self._peer)
        except OSError as error:
            raise ConnectionLost(f"cannot open UDP link to {host}:{port}: {error}") from error
        self._socket.setblocking(False)

    def send(self, message: Setpoint | Request) -> None:
        self._sequence += 1
        data = encode(message, self._sequence, time.monotonic_ns())
        try:
            self._socket.send(data)
        except OSError as error:
            raise ConnectionLost(f"hexapod {self._peer[0]}:{self._peer[1]}: {error}") from error

    def drain(self) -> list[Response]:
        """Take every datagram waiting; telemetry goes to ``on_telemetry``, responses back."""
        responses = []
        while True:
            try:
                data = self._socket.recv(MAX_SIZE + 1)
            except BlockingIOError:
                return responses
            except OSError as error:
                raise ConnectionLost(f"hexapod {self._peer[0]}:{self._peer[1]}: {error}") from error
            received = time.monotonic()
            try:
                datagram = decode(data)
            except DriverFault as fault:
                self._on_bad(fault)
                continue
            self._dispatch(datagram, received, responses)

    def request(self, command: Command, args: tuple[float, ...] = (0.0,) * 8) -> Response:
        """Send a request and wait for its response, resending up to ``retries`` times."""
        self._request_id += 1
        request = Request(self._request_id, command, tuple(float(a) for a in args))
        for _ in range(self._retries + 1):
            self.send(request)
            deadline = time.monotonic() + self._timeout
            while (remaining := deadline - time.monotonic()) > 0:
                select.select([self._socket], [], [], remaining)
                for response in self.drain():
                    if response.request_id == request.request_id:
                        return response
        raise CommunicationTimeout(
            f"hexapod {self._peer[0]}:{self._peer[1]}: no answer to {command.name} within "
            f"{self._timeout} s, {self._retries + 1} attempts"
        )

    def wait_readable(self, timeout: float) -> None:
        select.select([self._socket], [], [], timeout)

    def close(self) -> None:
        self._socket.close()

    def _dispatch(self, datagram: Datagram, received: float, responses: list[Response]) -> None:
        message = datagram.message
        if isinstance(message, Telemetry):
            self._on_telemetry(message, received)
        elif isinstance(message, Response):
            responses.append(message)
