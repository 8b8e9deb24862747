"""A simulated hexapod controller: the UDP peer of :mod:`.driver`, with plants behind it.

The legs follow their set-points (:class:`.leg_plant.LegPlant`); the platform pose comes
from the leg lengths by forward kinematics; the wrench and the redundant leg's load-stud
force come from callables of the pose, so a rig simulation can put a stiff environment and
a redundant leg behind it. Like the real controller it holds the legs when set-points stop
for longer than the hold timeout, and it sends telemetry every cycle to whoever spoke last.

Run it as a process of its own::

    python -m stewart_apc_drivers.hexapod.simulator --platform paper-inner --port 0

It prints ``port N`` once it listens. Tests reach the fault switches (:meth:`inject`)
through the rig simulation's control pipe.
"""

import argparse
import math
import random
import socket
import sys
import threading
import time
from collections.abc import Callable

import numpy as np

from stewart_apc.description import Platform, load_platform
from stewart_apc.drivers.faults import DriverFault
from stewart_apc.environment import StiffEnvironment
from stewart_apc.errors import ConvergenceError
from stewart_apc.kinematics import forward_kinematics, leg_geometry
from stewart_apc_drivers.hexapod.driver import VENDOR_ID
from stewart_apc_drivers.hexapod.leg_plant import LegPlant
from stewart_apc_drivers.hexapod.wire import (
    AMPLIFIER_FAULT_MASK,
    HEARTBEAT_LOST,
    MAX_SIZE,
    VERSION,
    Command,
    ControllerState,
    Request,
    Response,
    Setpoint,
    SetpointMode,
    Status,
    Telemetry,
    decode,
    encode,
)

PRODUCT_CODE = 0x00000209  # a VT209 hexapod
FIRMWARE = 0x00010000
PAPER_STIFFNESS = (100.0, 100.0, 400.0, 8.0, 8.0, 4.0)  # N/mm, N*m/deg, as the simulations


class HexapodSimulator:
    """The controller on ``127.0.0.1:port`` (0 picks a free port; see :attr:`port`).

    ``wrench(pose) -> (6,)`` is the wrench on the platform; ``load_stud(pose, dt)`` the
    redundant leg's force, advanced by ``dt``. Fault switches, set through
    :meth:`inject`: ``drop`` (telemetry datagrams to drop), ``loss`` (probability of
    dropping each), ``reorder`` (datagrams to send after their successor), ``corrupt``
    (datagrams to send with a bad CRC), ``silent`` (stop answering and sending),
    ``amplifier_fault`` (leg-fault bits, as :data:`AMPLIFIER_FAULT_MASK`).
    """

    def __init__(
        self,
        platform: Platform,
        port: int = 0,
        cycle_hz: float = 1000.0,
        tau: float = 0.005,
        wrench: Callable[[np.ndarray], np.ndarray] | None = None,
        load_stud: Callable[[np.ndarray, float], float] | None = None,
        product_code: int = PRODUCT_CODE,
        seed: int = 0,
    ):
        self.platform = platform
        self.cycle_hz = cycle_hz
        self.product_code = product_code
        self._wrench = wrench or (lambda pose: np.zeros(6))
        self._load_stud = load_stud or (lambda pose, dt: 0.0)
        home = leg_geometry(platform, platform.home).lengths[0, :6]
        strokes = platform.strokes()[:6]
        self.stroke = (float(strokes[:, 0].max()), float(strokes[:, 1].min()))
        self.legs = LegPlant(home, tau, max_speed=0.05)
        self.pose = np.array(platform.home, dtype=float)
        self.target = home.copy()
        self.state = ControllerState.DISABLED
        self.fault_bits = 0
        self.hold_timeout = 0.05
        self.heartbeat = 0
        self._last_setpoint = 0.0
        self._client: tuple[str, int] | None = None
        self._sequences = {Telemetry: 0, Response: 0}
        self._held: bytes | None = None
        self.switches = {
            "drop": 0,
            "loss": 0.0,
            "reorder": 0,
            "corrupt": 0,
            "silent": False,
            "amplifier_fault": 0,
        }
        self._random = random.Random(seed)
        self._socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._socket.bind(("127.0.0.1", port))
        self._socket.settimeout(0.0)
        self.port = self._socket.getsockname()[1]
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def inject(self, **switches) -> None:
        """Set fault switches by name (see the class docstring)."""
        with self._lock:
            for name, value in switches.items():
                if name not in self.switches:
                    raise KeyError(
                        f"no fault switch {name!r}; switches: {', '.join(self.switches)}"
                    )
                self.switches[name] = value

    def start(self) -> None:
        self._thread = threading.Thread(target=self.serve, name="hexapod-simulator", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        self._socket.close()

    def serve(self) -> None:
        """Run controller cycles at ``cycle_hz`` until :meth:`stop`."""
        period = 1.0 / self.cycle_hz
        last = next_cycle = time.perf_counter()
        while not self._stop.is_set():
            now = time.perf_counter()
            with self._lock:
                self._receive(now)
                self._cycle(now, min(now - last, 10 * period))
            last = now
            next_cycle += period
            delay = next_cycle - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            else:
                next_cycle = time.perf_counter()  # fell behind: do not try to catch up

    def _receive(self, now: float) -> None:
        while True:
            try:
                data, sender = self._socket.recvfrom(MAX_SIZE + 1)
            except (BlockingIOError, ConnectionRefusedError):
                return
            if self.switches["silent"]:
                continue
            try:
                message = decode(data).message
            except DriverFault:
                continue  # a controller ignores what it cannot trust
            self._client = sender
            if isinstance(message, Setpoint):
                self._take_setpoint(message, now)
            elif isinstance(message, Request):
                self._send(self._answer(message, now))

    def _take_setpoint(self, setpoint: Setpoint, now: float) -> None:
        self.heartbeat = setpoint.heartbeat
        self._last_setpoint = now
        if self.state is not ControllerState.ENABLED:
            return
        if not setpoint.enable:
            self.target = self.legs.lengths.copy()
            return
        values = np.asarray(setpoint.values, dtype=float)
        if setpoint.mode is SetpointMode.POSE:
            values = leg_geometry(self.platform, values).lengths[0, :6]
        self.target = np.clip(values, *self.stroke)

    def _answer(self, request: Request, now: float) -> Response:
        ok = Status.OK
        if request.command == Command.GET_INFO:
            values = (VENDOR_ID, self.product_code, 1, FIRMWARE, VERSION, self.cycle_hz, 0, 0)
            return Response(request.request_id, request.command, ok, tuple(map(float, values)))
        if request.command == Command.SET_LIMITS:
            lo, hi, speed, hold = request.args[:4]
            if not all(math.isfinite(v) for v in request.args) or speed <= 0 or hold <= 0:
                return Response(request.request_id, request.command, Status.BAD_ARGUMENT)
            if (lo, hi) != (0.0, 0.0):
                if not 0 < lo < hi:
                    return Response(request.request_id, request.command, Status.BAD_ARGUMENT)
                self.stroke = (lo, hi)
            self.legs.max_speed, self.hold_timeout = speed, hold
            return Response(request.request_id, request.command, ok)
        if request.command == Command.ENABLE:
            if self.fault_bits & AMPLIFIER_FAULT_MASK:
                return Response(request.request_id, request.command, Status.REFUSED)
            self.state, self.fault_bits = ControllerState.ENABLED, 0
            self.target = self.legs.lengths.copy()
            self._last_setpoint = now
            return Response(request.request_id, request.command, ok)
        if request.command == Command.DISABLE:
            self.state = ControllerState.DISABLED
            self.fault_bits &= ~HEARTBEAT_LOST
            self.target = self.legs.lengths.copy()
            return Response(request.request_id, request.command, ok)
        return Response(request.request_id, request.command, Status.UNKNOWN_COMMAND)

    def _cycle(self, now: float, dt: float) -> None:
        amplifier = self.switches["amplifier_fault"] & AMPLIFIER_FAULT_MASK
        if amplifier:
            self.fault_bits |= amplifier
            self.state = ControllerState.FAULT
        if self.state is ControllerState.ENABLED and now - self._last_setpoint > self.hold_timeout:
            self.state = ControllerState.HOLD
            self.fault_bits |= HEARTBEAT_LOST
        if self.state is not ControllerState.ENABLED:
            self.target = self.legs.lengths.copy()
        self.legs.step(self.target, dt)
        try:
            self.pose = forward_kinematics(
                self.platform, self.legs.lengths, guess=self.pose, tol=1e-10, max_iter=20
            )[0]
        except ConvergenceError:
            self.fault_bits |= AMPLIFIER_FAULT_MASK
            self.state = ControllerState.FAULT
        wrench = np.asarray(self._wrench(self.pose), dtype=float)
        stud = float(self._load_stud(self.pose, dt))
        if self._client is None or self.switches["silent"]:
            return
        self._send(
            Telemetry(
                0,
                0,
                self.heartbeat,
                self.state,
                self.fault_bits,
                tuple(self.legs.lengths.tolist()),
                tuple(wrench.tolist()),
                stud,
            )
        )

    def _send(self, message: Telemetry | Response) -> None:
        # Each message type is numbered on its own, so a gap in telemetry means a loss.
        self._sequences[type(message)] += 1
        data = encode(message, self._sequences[type(message)], time.monotonic_ns())
        if isinstance(message, Telemetry):
            s = self.switches
            if s["drop"] > 0:
                s["drop"] -= 1
                return
            if s["loss"] and self._random.random() < s["loss"]:
                return
            if s["corrupt"] > 0:
                s["corrupt"] -= 1
                data = data[:-1] + bytes((data[-1] ^ 0x01,))
            if s["reorder"] > 0 and self._held is None:
                s["reorder"] -= 1
                self._held = data
                return
        self._sendto(data)
        if self._held is not None and isinstance(message, Telemetry):
            held, self._held = self._held, None
            self._sendto(held)

    def _sendto(self, data: bytes) -> None:
        try:
            self._socket.sendto(data, self._client)
        except OSError:
            self._client = None  # the client went away; wait for it to speak again


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Simulated hexapod controller on 127.0.0.1")
    parser.add_argument("--platform", default="paper-inner")
    parser.add_argument("--port", type=int, default=0)
    parser.add_argument("--cycle-hz", type=float, default=1000.0)
    parser.add_argument(
        "--stiffness",
        default=",".join(map(str, PAPER_STIFFNESS)),
        help="stiff environment about the interaction point, N/mm x3 and N*m/deg x3",
    )
    args = parser.parse_args(argv)
    platform = load_platform(args.platform)
    environment = StiffEnvironment.from_edge(
        platform, [float(v) for v in args.stiffness.split(",")]
    )
    simulator = HexapodSimulator(
        platform,
        args.port,
        args.cycle_hz,
        wrench=lambda pose: environment.wrench(pose[None])[0],
    )
    print(f"port {simulator.port}", flush=True)
    try:
        simulator.serve()
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
