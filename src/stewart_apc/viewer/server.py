"""A meshcat server in a subprocess and a client for it whose every reply has a deadline.

meshcat's own launcher always takes the first free port and its client waits for replies
for ever; a viewer that must report a busy port, and tests that must not hang, need both
bounded. ``python -m stewart_apc.viewer.server [--port N]`` runs meshcat's bridge and
prints its ``zmq_url=`` and ``web_url=`` lines like meshcat's launcher.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import umsgpack
import zmq
from meshcat.servers.zmqserver import ZMQWebSocketBridge

from stewart_apc.errors import InputError

PORT_IN_USE = 3


class ViewerServer:
    """A running meshcat server (``with ViewerServer() as server: server.send(...)``).

    ``port`` is the web port (None: the first free one from 7000); a busy one raises
    :class:`InputError`. Every request waits at most ``timeout`` seconds for its reply.
    """

    def __init__(self, port: int | None = None, timeout: float = 20.0):
        self.timeout = timeout
        self._log = tempfile.NamedTemporaryFile(prefix="meshcat-", suffix=".log")
        command = [sys.executable, "-u", "-m", "stewart_apc.viewer.server"]
        if port is not None:
            command += ["--port", str(port)]
        # its own session, so a Ctrl-C meant for the viewer command does not kill it first
        self._process = subprocess.Popen(
            command,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
        )
        try:
            self.zmq_url, self.web_url = self._urls(port)
            self._socket = zmq.Context.instance().socket(zmq.REQ)
            self._socket.setsockopt(zmq.RCVTIMEO, int(1000 * timeout))
            self._socket.setsockopt(zmq.SNDTIMEO, int(1000 * timeout))
            self._socket.setsockopt(zmq.LINGER, 0)
            self._socket.connect(self.zmq_url)
        except BaseException:
            self.close()
            raise

    def send(self, command) -> None:
        """Send one meshcat command (``SetObject``, ``SetTransform``, ...)."""
        data = command.lower()
        path = data.get("path", "")
        self._request([data["type"].encode(), path.encode(), umsgpack.packb(data)])

    def send_all(self, commands) -> None:
        for command in commands:
            self.send(command)

    def static_html(self) -> str:
        """The scene so far as one HTML page with the viewer's script inlined (meshcat's
        ``static_html``)."""
        return self._request([b"get_scene"]).decode("utf-8")

    def close(self) -> None:
        socket = getattr(self, "_socket", None)
        if socket is not None:
            socket.close()
        if self._process.poll() is None:
            self._process.kill()
        self._process.wait(timeout=self.timeout)
        self._log.close()

    def __enter__(self) -> ViewerServer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _request(self, frames: list[bytes]) -> bytes:
        try:
            self._socket.send_multipart(frames)
            return self._socket.recv()
        except zmq.Again:
            raise TimeoutError(
                f"the meshcat server at {self.zmq_url} did not answer within {self.timeout} s"
            ) from None

    def _urls(self, port: int | None) -> tuple[str, str]:
        deadline = time.monotonic() + self.timeout
        while time.monotonic() < deadline:
            lines = Path(self._log.name).read_text().splitlines()
            urls = dict(
                line.split("=", 1) for line in lines if line.startswith(("zmq_url=", "web_url="))
            )
            if len(urls) == 2:
                return urls["zmq_url"], urls["web_url"]
            if self._process.poll() is not None:
                if self._process.returncode == PORT_IN_USE:
                    raise InputError("port", port, "is in use; choose another or leave it out")
                raise RuntimeError(f"the meshcat server exited: {' '.join(lines[-5:])}")
            time.sleep(0.05)
        raise TimeoutError(f"the meshcat server did not start within {self.timeout} s")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="meshcat server on a chosen web port")
    parser.add_argument("--port", type=int, default=None)
    args = parser.parse_args(argv)
    try:
        bridge = ZMQWebSocketBridge(port=args.port)
    except OSError as exc:
        print(f"port {args.port}: {exc}", file=sys.stderr)
        return PORT_IN_USE
    print(f"zmq_url={bridge.zmq_url}")
    print(f"web_url={bridge.web_url}")
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
