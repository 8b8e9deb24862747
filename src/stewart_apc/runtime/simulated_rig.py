"""The whole rig simulated in one separate process, for running the stack on one machine.

Behind the hexapod simulator's UDP port sit the six legs, the platform and a stiff
environment; the EPOS2 peer on a pty drives the redundant leg, whose spring (Eq. 21)
pushes on the platform and is what the load stud reads; the load-cell peer on a second pty
streams the environment's wrench with the AMTI cell's noise. Everything couples through
the platform pose, so it lives in one process; its own interpreter keeps its threads off
the control loop's.

:class:`SimulatedRig` starts the process and tells the runtime where the peers listen;
its :meth:`SimulatedRig.inject` reaches the fault switches of each peer.
"""

from __future__ import annotations

import contextlib
import json
import select
import subprocess
import sys
import threading
from dataclasses import asdict
from typing import Any

import numpy as np

from stewart_apc.description import load_platform
from stewart_apc.environment import StiffEnvironment
from stewart_apc.kinematics import leg_geometry
from stewart_apc.redundant_leg import RedundantLegParams, redundant_leg_preload
from stewart_apc.sim.force_tracking import leg_parameters

STIFFNESS = (100.0, 100.0, 400.0, 8.0, 8.0, 4.0)  # N/mm, N*m/deg, as the simulations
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
        self._x_s = None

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


def serve(spec: dict[str, Any], commands, replies) -> None:
    """The process: build the peers, report their ports, obey one JSON command a line."""
    from stewart_apc_drivers.epos2.sim import Rs232Peer, SimulatedEpos2
    from stewart_apc_drivers.hexapod.simulator import HexapodSimulator
    from stewart_apc_drivers.loadcell.frames import parse_layout
    from stewart_apc_drivers.loadcell.sim import LoadCellPeer

    platform = load_platform(spec["platform"])
    environment = StiffEnvironment.from_edge(platform, list(spec["stiffness"]))
    table = dict(spec["params"], preload_limits=tuple(spec["params"]["preload_limits"]))
    params = leg_parameters(platform, RedundantLegParams(**table))
    leg = RedundantLegActuator(params, spec["initial_preload"])
    home_length = float(leg_geometry(platform, platform.home).lengths[0, 6])
    extra = np.zeros(6)
    latest = [np.zeros(6)]

    def wrench(pose: np.ndarray) -> np.ndarray:
        latest[0] = environment.wrench(pose[None])[0] + extra
        return latest[0]

    def load_stud(pose: np.ndarray, dt: float) -> float:
        length = float(leg_geometry(platform, pose).lengths[0, 6])
        return leg.preload(length - home_length, dt)

    hexapod = HexapodSimulator(
        platform,
        cycle_hz=spec["hexapod_cycle_hz"],
        wrench=wrench,
        load_stud=load_stud,
        product_code=spec["hexapod_product_code"],
        seed=spec["seed"],
    )
    epos2 = SimulatedEpos2(
        screw_lead=spec["screw_lead"],
        encoder_counts=spec["encoder_counts"],
        node_id=spec["node_id"],
        plant=leg.plant,
        **({"product_code": spec["epos2_product_code"]} if spec["epos2_product_code"] else {}),
    )
    rs232 = Rs232Peer(epos2)
    load_cell = LoadCellPeer(
        lambda: latest[0],
        parse_layout(spec["layout"], "load_cell.layout"),
        np.asarray(spec["calibration"], dtype=float),
        seed=spec["seed"],
    )
    hexapod.start()
    _reply(
        replies, {"hexapod": hexapod.port, "redundant_leg": rs232.port, "load_cell": load_cell.port}
    )
    for line in commands:
        peer, switches = json.loads(line)
        if peer == "stop":
            break
        if peer == "hexapod":
            hexapod.inject(**switches)
        elif peer == "load_cell":
            load_cell.inject(**switches)
        elif peer == "redundant_leg":
            epos2.trip(switches["error_code"])
        elif peer == "load":
            extra[:] = switches["wrench"]
        _reply(replies, "ok")
    hexapod.stop()
    load_cell.close()
    rs232.close()


def _reply(replies, message) -> None:
    replies.write(json.dumps(message) + "\n")
    replies.flush()


class SimulatedRig:
    """The simulated rig's process (``python -m stewart_apc.runtime.simulated_rig``, the
    spec as JSON on the first line of its stdin); ``ports`` maps each driver role to its
    peer's address."""

    def __init__(self, spec: dict[str, Any]):
        self.process = subprocess.Popen(
            [sys.executable, "-m", "stewart_apc.runtime.simulated_rig"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        self._lock = threading.Lock()
        self.process.stdin.write(json.dumps(spec) + "\n")
        self.process.stdin.flush()
        ready, _, _ = select.select([self.process.stdout], [], [], START_TIMEOUT)
        line = self.process.stdout.readline() if ready else ""
        if not line:
            self.kill()
            raise RuntimeError(f"the simulated rig did not start within {START_TIMEOUT} s")
        self.ports: dict[str, Any] = json.loads(line)

    def inject(self, peer: str, **switches) -> None:
        """Set fault switches: ``hexapod`` or ``load_cell`` switches by name,
        ``redundant_leg`` ``error_code=`` to trip the drive, ``load`` ``wrench=`` (6) to
        add an external wrench on the platform."""
        with self._lock:
            self.process.stdin.write(json.dumps([peer, switches]) + "\n")
            self.process.stdin.flush()
            self.process.stdout.readline()

    def kill(self) -> None:
        """Kill the process outright, as a crash would."""
        self.process.kill()
        self.process.wait()

    def close(self) -> None:
        if self.process.poll() is None:
            try:
                self.process.stdin.write(json.dumps(["stop", {}]) + "\n")
                self.process.stdin.close()
                self.process.wait(5.0)
            except (OSError, subprocess.TimeoutExpired):
                self.kill()
        for stream in (self.process.stdin, self.process.stdout):
            with contextlib.suppress(OSError):
                stream.close()


def simulation_spec(rig, seed: int | None = None) -> dict[str, Any]:
    """What the simulated rig needs from a rig: the platform, the devices' settings."""
    from stewart_apc_drivers.loadcell.driver import calibration_matrix

    sim = rig.simulation or {}
    epos2 = rig.drivers["redundant_leg"]
    load_cell = rig.drivers["load_cell"]
    return {
        "platform": rig.platform.source or rig.platform.name,
        "stiffness": list(sim.get("stiffness", STIFFNESS)),
        "hexapod_cycle_hz": float(sim.get("hexapod_cycle_hz", 1000.0)),
        "hexapod_product_code": int(sim.get("hexapod_product_code", 0x209)),
        "epos2_product_code": int(sim.get("epos2_product_code", 0)),
        "seed": int(sim.get("seed", 0) if seed is None else seed),
        "params": asdict(rig.params),
        "initial_preload": float(sim.get("initial_preload_N", rig.platform.limits.initial)),
        "screw_lead": float(epos2["screw_lead"]),
        "encoder_counts": int(epos2["encoder_counts"]),
        "node_id": int(epos2.get("node_id", 1)),
        "layout": dict(load_cell.get("layout", {})),
        "calibration": calibration_matrix(load_cell, "drivers.load_cell").tolist(),
    }


if __name__ == "__main__":
    serve(json.loads(sys.stdin.readline()), sys.stdin, sys.stdout)
