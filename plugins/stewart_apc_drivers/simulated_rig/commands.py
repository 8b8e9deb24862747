"""The simulated rig's command channel: one JSON line ``[peer, switches]`` per command,
over the process's stdin (:func:`serve`) or a Unix socket (:func:`serve_socket`, what
``stewart-apc simulate rig`` serves; :func:`query` is its client)."""

from __future__ import annotations

import contextlib
import json
import os
import socket
import threading
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import IO, Any

from stewart_apc_drivers.simulated_rig.peers import Peers


def serve(spec: dict[str, Any], commands: Iterable[str], replies: IO[str]) -> None:
    """The process: build the peers, report their ports, obey one JSON command a line."""
    peers = Peers(spec)
    _reply(replies, peers.ports)
    try:
        for line in commands:
            if json.loads(line)[0] == "stop":
                break
            _reply(replies, peers.answer(line))
    finally:
        peers.close()


def serve_socket(
    spec: dict[str, Any],
    path: Path,
    stop: threading.Event,
    ready: Callable[[dict[str, Any]], None],
) -> None:
    """The rig on its own: the same commands, one JSON line each, on the Unix socket
    ``path`` (mode 0600) until ``stop`` is set; ``ready(ports)`` once the peers listen."""
    peers = Peers(spec)
    server = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        with _private_umask():
            server.bind(str(path))
        server.listen()
        server.settimeout(0.2)
        ready(peers.ports)
        while not stop.is_set():
            try:
                connection, _ = server.accept()
            except TimeoutError:
                continue
            threading.Thread(target=_session, args=(peers, connection), daemon=True).start()
    finally:
        server.close()
        path.unlink(missing_ok=True)
        peers.close()


def _session(peers: Peers, connection: socket.socket) -> None:
    with connection, connection.makefile("rw", encoding="utf-8", newline="\n") as stream:
        for line in stream:
            _reply(stream, peers.answer(line))


@contextlib.contextmanager
def _private_umask() -> Iterator[None]:
    previous = os.umask(0o077)
    try:
        yield
    finally:
        os.umask(previous)


def query(path: str | Path, peer: str, **switches: Any) -> Any:
    """One command to a rig served by :func:`serve_socket` (``peer="state"`` asks the
    devices for their state)."""
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as client:
        client.settimeout(5.0)
        client.connect(str(path))
        with client.makefile("rw", encoding="utf-8", newline="\n") as stream:
            _reply(stream, [peer, switches])
            return json.loads(stream.readline())


def _reply(replies: IO[str], message: object) -> None:
    replies.write(json.dumps(message) + "\n")
    replies.flush()
