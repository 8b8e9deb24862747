"""The whole rig simulated in one separate process, for running the stack on one machine.

Behind the hexapod simulator's UDP port sit the six legs, the platform and a stiff
environment; the EPOS2 peer on a pty drives the redundant leg, whose spring (Eq. 21)
pushes on the platform and is what the load stud reads; the load-cell peer on a second pty
streams the environment's wrench with the AMTI cell's noise. Everything couples through
the platform pose, so it lives in one process; its own interpreter keeps its threads off
the control loop's.

:class:`SimulatedRig` starts the process and tells the runtime where the peers listen;
its :meth:`SimulatedRig.inject` reaches the fault switches of each peer and
:meth:`SimulatedRig.state` asks the devices themselves for their state (the EPOS2's
statusword, the controller's state), which is how tests judge a run. The controller's
"enabled" output is wired to the EPOS2's interlock input when the EPOS2's driver table
names one, so the drive stops when the controller disables itself. :func:`serve_socket`
runs the same rig on its own, commanded over a Unix socket (``stewart-apc simulate rig``).
"""

from __future__ import annotations

import contextlib
import json
import os
import select
import socket
import subprocess
import sys
import tempfile
import threading
from collections.abc import Callable, Iterable, Iterator
from dataclasses import asdict, replace
from pathlib import Path
from typing import IO, Any

import numpy as np
from stewart_apc_drivers.hexapod.keyfile import write_key_file

from stewart_apc.arrays import FloatArray
from stewart_apc.control.redundant_leg import RedundantLegParams, redundant_leg_preload
from stewart_apc.model.description import load_platform
from stewart_apc.model.environment import StiffEnvironment
from stewart_apc.model.kinematics import leg_geometry
from stewart_apc.runtime.realtime import request_realtime
from stewart_apc.runtime.rig import Rig, SimulationTable
from stewart_apc.sim.force_tracking import leg_parameters

START_TIMEOUT = 60.0  # s; a spawned interpreter imports numpy, scipy and pinocchio


class RedundantLegActuator:
    """The redundant leg behind the EPOS2: a stiff velocity loop on the ballscrew (the
    drive's own 10 kHz loop, a first-order lag ``tau``) and the MSD spring of Eq. 21
    between the ballscrew and the platform. Starts at rest at ``initial_preload``."""

    def __init__(self, params: RedundantLegParams, initial_preload: float, tau: float = 0.002):
        self.params = params
        self.tau = tau
        g_s = params.gravity_along_leg
        self.x_b = (initial_preload - params.msd_piston_mass * g_s) / params.msd_stiffness
        self.v_b = 0.0
        self.command = 0.0
        self._x_s: float | None = None

    def plant(self, velocity_command: float, dt: float) -> tuple[float, float]:
        """The EPOS2's view: it sets the velocity, it reads the ballscrew."""
        self.command = velocity_command
        return self.x_b, self.v_b

    def preload(self, x_s: float, dt: float) -> float:
        """Advance ``dt`` with the leg's length change ``x_s``; the force on the platform."""
        v_s = 0.0 if self._x_s is None or dt <= 0 else (x_s - self._x_s) / dt
        self._x_s = x_s
        self.v_b += (self.command - self.v_b) * (1.0 - np.exp(-dt / self.tau))
        self.x_b += self.v_b * dt
        return redundant_leg_preload(self.params, self.x_b, self.v_b, x_s, v_s, 0.0)


class Peers:
    """The simulated devices of one rig and the commands that reach them."""

    def __init__(self, spec: dict[str, Any]):
        from stewart_apc_drivers.epos2.sim import Rs232Peer, SimulatedEpos2

        # The devices it stands for run on their own hardware: give their threads the
        # loop's footing (asked before they start, so they inherit it).
        self.realtime = request_realtime(spec.get("realtime_priority", 0), lock_memory=False)
        from stewart_apc_drivers.hexapod.simulator import HexapodSimulator
        from stewart_apc_drivers.loadcell.frames import parse_layout
        from stewart_apc_drivers.loadcell.sim import LoadCellPeer

        platform = load_platform(spec["platform"])
        environment = StiffEnvironment.from_edge(platform, list(spec["stiffness"]))
        table = dict(spec["params"], preload_limits=tuple(spec["params"]["preload_limits"]))
        params = leg_parameters(platform, RedundantLegParams(**table))
        leg = RedundantLegActuator(params, spec["initial_preload"])
        home_length = float(leg_geometry(platform, platform.home).lengths[0, 6])
        self.extra = np.zeros(6)
        latest = [np.zeros(6)]
        self._lock = threading.Lock()

        def wrench(pose: FloatArray) -> FloatArray:
            latest[0] = environment.wrench(pose[None])[0] + self.extra
            return latest[0]

        def load_stud(pose: FloatArray, dt: float) -> float:
            length = float(leg_geometry(platform, pose).lengths[0, 6])
            return leg.preload(length - home_length, dt)

        self.epos2 = SimulatedEpos2(
            screw_lead=spec["screw_lead"],
            encoder_counts=spec["encoder_counts"],
            node_id=spec["node_id"],
            plant=leg.plant,
            **({"product_code": spec["epos2_product_code"]} if spec["epos2_product_code"] else {}),
        )
        interlock = spec.get("interlock_input")

        def on_state(state: str) -> None:
            # The controller's "enabled" output wired to the EPOS2's interlock input: the
            # drive stops when the controller disables (heartbeat loss, fault, DISABLE).
            if interlock is not None:
                self.epos2.set_digital_input(interlock, state in ("ENABLED", "HOLD"))

        self.hexapod = HexapodSimulator(
            platform,
            cycle_hz=spec["hexapod_cycle_hz"],
            wrench=wrench,
            load_stud=load_stud,
            product_code=spec["hexapod_product_code"],
            seed=spec["seed"],
            key=bytes.fromhex(spec["key"]),
            on_state=on_state,
        )
        on_state(self.hexapod.controller_state)
        self.rs232 = Rs232Peer(self.epos2)
        self.load_cell = LoadCellPeer(
            lambda: latest[0],
            parse_layout(spec["layout"], "load_cell.layout"),
            np.asarray(spec["calibration"], dtype=float),
            seed=spec["seed"],
        )
        self.hexapod.start()
        self.ports = {
            "hexapod": self.hexapod.port,
            "redundant_leg": self.rs232.port,
            "load_cell": self.load_cell.port,
        }

    def dispatch(self, peer: str, switches: dict[str, Any]) -> Any:
        """One command: fault switches by peer, ``load`` a wrench, ``state`` a query."""
        with self._lock:
            if peer == "hexapod":
                self.hexapod.inject(**switches)
            elif peer == "load_cell":
                self.load_cell.inject(**switches)
            elif peer == "redundant_leg":
                if "error_code" in switches:
                    self.epos2.trip(switches["error_code"])
                else:
                    self.rs232.inject(**switches)
            elif peer == "load":
                self.extra[:] = switches["wrench"]
            elif peer == "state":
                return self.state()
            else:
                raise KeyError(f"no peer {peer!r}")
            return "ok"

    def answer(self, line: str) -> Any:
        """The reply to one JSON command line ``[peer, switches]``; a bad command is
        answered with its error, never fatal to the rig."""
        try:
            peer, switches = json.loads(line)
            return self.dispatch(peer, switches)
        except Exception as error:
            return {"error": f"{type(error).__name__}: {error}"}

    def state(self) -> dict[str, Any]:
        """What the devices themselves report: the EPOS2's statusword and velocity
        demand, the controller's state and counters."""
        return {
            "redundant_leg": {
                "statusword": self.epos2.statusword,
                "operation_enabled": self.epos2.statusword & 0x6F == 0x27,
                "velocity_demand": self.epos2.velocity_demand,
            },
            "hexapod": {
                "state": self.hexapod.controller_state,
                "counters": dict(self.hexapod.counters),
            },
        }

    def close(self) -> None:
        self.hexapod.stop()
        self.load_cell.close()
        self.rs232.close()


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


class SimulatedRig:
    """The simulated rig's process (``python -m stewart_apc.runtime.simulated_rig``, the
    spec as JSON on the first line of its stdin); ``ports`` maps each driver role to its
    peer's address; :meth:`connect` points a rig's driver tables at it (ports, and the
    key file of the controller link, made for this run)."""

    def __init__(self, spec: dict[str, Any]):
        self._keys = tempfile.TemporaryDirectory(prefix="stewart-apc-key-")
        self.key_file = Path(self._keys.name) / "hexapod.key"
        key = write_key_file(self.key_file)
        self.process = subprocess.Popen(
            [sys.executable, "-m", "stewart_apc.runtime.simulated_rig"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        self._commands, self._replies = _pipes(self.process)
        self._lock = threading.Lock()
        self._commands.write(json.dumps({**spec, "key": key.hex()}) + "\n")
        self._commands.flush()
        ready, _, _ = select.select([self._replies], [], [], START_TIMEOUT)
        line = self._replies.readline() if ready else ""
        if not line:
            code = self.process.poll()
            self.kill()
            if code is not None:
                raise RuntimeError(f"the simulated rig exited with code {code} at start-up")
            raise RuntimeError(f"the simulated rig did not start within {START_TIMEOUT} s")
        self.ports: dict[str, Any] = json.loads(line)

    def connect(self, rig: Rig) -> Rig:
        """``rig`` with its drivers pointed at these peers and no [simulation] table."""
        return replace(rig, drivers=connected_drivers(rig.drivers, self.ports, self.key_file),
                       simulation=None)  # fmt: skip

    def inject(self, peer: str, **switches: Any) -> Any:
        """Set fault switches: ``hexapod`` or ``load_cell`` switches by name,
        ``redundant_leg`` ``error_code=`` to trip the drive (or the RS232 link's
        switches), ``load`` ``wrench=`` (6) to add an external wrench on the platform;
        ``state`` returns the devices' own state."""
        with self._lock:
            self._commands.write(json.dumps([peer, switches]) + "\n")
            self._commands.flush()
            return json.loads(self._replies.readline())

    def state(self) -> dict[str, Any]:
        devices: dict[str, Any] = self.inject("state")
        return devices

    def kill(self) -> None:
        """Kill the process outright, as a crash would."""
        self.process.kill()
        self.process.wait()

    def close(self) -> None:
        if self.process.poll() is None:
            try:
                self._commands.write(json.dumps(["stop", {}]) + "\n")
                self._commands.close()
                self.process.wait(5.0)
            except (OSError, subprocess.TimeoutExpired):
                self.kill()
        for stream in (self._commands, self._replies):
            with contextlib.suppress(OSError):
                stream.close()
        self._keys.cleanup()


def _pipes(process: subprocess.Popen[str]) -> tuple[IO[str], IO[str]]:
    """The process's stdin and stdout, which ``stdin=PIPE, stdout=PIPE`` always open."""
    if process.stdin is None or process.stdout is None:
        raise RuntimeError("the simulated rig's process has no pipes")
    return process.stdin, process.stdout


def connected_drivers(
    drivers: dict[str, dict[str, Any]], ports: dict[str, Any], key_file: Path
) -> dict[str, dict[str, Any]]:
    """The driver tables with the simulated peers' ports and the link's key file."""
    tables = {role: {**table, "port": ports[role]} for role, table in drivers.items()}
    tables["hexapod"]["key_file"] = str(key_file)
    return tables


def simulation_spec(rig: Rig, seed: int | None = None) -> dict[str, Any]:
    """What the simulated rig needs from a rig: the platform, the devices' settings."""
    from stewart_apc_drivers.loadcell.driver import calibration_matrix

    sim = rig.simulation or SimulationTable().model_dump()
    epos2 = rig.drivers["redundant_leg"]
    load_cell = rig.drivers["load_cell"]
    initial = sim["initial_preload_N"]
    return {
        "platform": rig.platform.source or rig.platform.name,
        "stiffness": list(sim["stiffness"]),
        "hexapod_cycle_hz": float(sim["hexapod_cycle_hz"]),
        "hexapod_product_code": int(sim["hexapod_product_code"]),
        "epos2_product_code": int(sim["epos2_product_code"]),
        "seed": int(sim["seed"] if seed is None else seed),
        "params": asdict(rig.params),
        "initial_preload": float(rig.platform.limits.initial if initial is None else initial),
        "screw_lead": float(epos2["screw_lead"]),
        "encoder_counts": int(epos2["encoder_counts"]),
        "node_id": int(epos2.get("node_id", 1)),
        "interlock_input": epos2.get("interlock_input"),
        "realtime_priority": rig.realtime_priority,
        "layout": dict(load_cell.get("layout", {})),
        "calibration": calibration_matrix(load_cell, "drivers.load_cell").tolist(),
    }


if __name__ == "__main__":
    serve(json.loads(sys.stdin.readline()), sys.stdin, sys.stdout)
