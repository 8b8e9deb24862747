"""The simulated devices of one rig, in one process.

Behind the hexapod simulator's UDP port sit the six legs, the platform and a stiff
environment; the EPOS2 peer drives the redundant leg, whose spring (Eq. 21) pushes on the
platform and is what the load stud reads; the load-cell peer on a pty streams the
environment's wrench with the AMTI cell's noise. Everything couples through the platform
pose, so it lives in one process. The EPOS2 answers on a second pty (RS232) or, when its
driver is ``epos2_canopen``, as a CANopen node on a ``udp_multicast`` bus
(:mod:`.leg_link`). The controller's "enabled" output is wired to the EPOS2's interlock
input when the EPOS2's driver table names one, so the drive stops when the controller
disables itself (:mod:`.enabled_output`, whose switches delay it or cut it).

The devices stand for hardware with processors of its own, so their threads run at the
highest ordinary priority and not real-time: on this machine they would otherwise take
part of the real-time budget the kernel leaves the runtime's loop (see
:mod:`stewart_apc.runtime.realtime`); the rig's own process hands the interpreter lock
between them at the runtime's switch interval (:mod:`.__main__`).
"""

from __future__ import annotations

import gc
import json
import os
import sys
import threading
from dataclasses import asdict
from typing import Any

import numpy as np

from stewart_apc.arrays import FloatArray
from stewart_apc.control import RedundantLegParams, leg_parameters
from stewart_apc.model import StiffEnvironment, leg_geometry, load_platform
from stewart_apc.runtime import request_device_priority
from stewart_apc_drivers.epos2.simulated_drive import SimulatedEpos2
from stewart_apc_drivers.hexapod.simulator import HexapodSimulator
from stewart_apc_drivers.loadcell.frames import parse_layout
from stewart_apc_drivers.loadcell.sim import LoadCellPeer
from stewart_apc_drivers.simulated_rig.enabled_output import EnabledOutput
from stewart_apc_drivers.simulated_rig.leg_actuator import RedundantLegActuator
from stewart_apc_drivers.simulated_rig.leg_link import CanopenBus, leg_peer


class Peers:
    """The simulated devices of one rig and the commands that reach them."""

    def __init__(self, spec: dict[str, Any]):
        # Asked before the devices' threads start, so they inherit it. Real-time, they and
        # the loop asked for 1.3-1.5 cores at 1 kHz, and whichever CPU ran more than 95 %
        # of them in a second stopped them all for about 50 ms: the stalls that ended soak
        # runs on a silent load cell or a stale EPOS2 state.
        self.scheduling = request_device_priority(spec.get("device_nice", 0))
        platform = load_platform(spec["platform"])
        environment = StiffEnvironment.from_edge(platform, list(spec["stiffness"]))
        table: dict[str, Any] = {
            **spec["params"],
            "preload_limits": tuple(spec["params"]["preload_limits"]),
        }
        params = leg_parameters(platform, RedundantLegParams(**table))
        leg = RedundantLegActuator(
            params, spec["initial_preload"], spec["drive_lag"], spec["drive_delay"]
        )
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
        # The controller's "enabled" output wired to the EPOS2's interlock input: the drive
        # stops when the controller disables (heartbeat loss, fault, DISABLE).
        self.enabled_output = None if interlock is None else EnabledOutput(self.epos2, interlock)

        def on_state(state: str) -> None:
            if self.enabled_output is not None:
                self.enabled_output.follow(state)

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
        self.link = leg_peer(self.epos2, spec["link"])
        self.load_cell = LoadCellPeer(
            lambda: latest[0],
            parse_layout(spec["layout"], "load_cell.layout"),
            np.asarray(spec["calibration"], dtype=float),
            seed=spec["seed"],
        )
        # Everything built so far lives as long as the process. A full collection of it
        # (some 90,000 objects: numpy, scipy, pinocchio, numba) holds the interpreter
        # lock for 60-230 ms on a 2-core machine, longer than the load cell's 50 ms
        # stall timeout, and meanwhile no simulated device answers. Frozen, the
        # collector no longer visits it.
        gc.collect()
        gc.freeze()
        self.hexapod.start()
        self.ports = {
            "hexapod": self.hexapod.port,
            "redundant_leg": self.link.port,
            "load_cell": self.load_cell.port,
        }

    def dispatch(self, peer: str, switches: dict[str, Any]) -> Any:
        """One command: fault switches by peer (``interlock`` the wire from the controller's
        enabled output, :class:`EnabledOutput`), ``load`` a wrench, ``state`` a query."""
        with self._lock:
            if peer == "hexapod":
                self.hexapod.inject(**switches)
            elif peer == "load_cell":
                self.load_cell.inject(**switches)
            elif peer == "redundant_leg":
                if "error_code" in switches:
                    self.epos2.trip(switches["error_code"])
                else:
                    self.link.inject(**switches)
            elif peer == "interlock":
                if self.enabled_output is None:
                    raise KeyError("no interlock: the EPOS2's table names no interlock_input")
                self.enabled_output.inject(**switches)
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
        demand, the controller's state and counters; and the ``process``: its id, the
        CPU time it has used, how its threads are scheduled, its interpreter's switch
        interval (s), and the ``heap``: the
        objects frozen out of the collector and those it still visits."""
        times = os.times()
        return {
            "process": {
                "pid": os.getpid(),
                "cpu_s": times.user + times.system,
                "scheduling": self.scheduling.detail,
                "switch_interval_s": sys.getswitchinterval(),
            },
            "heap": {"frozen": gc.get_freeze_count(), "collected": len(gc.get_objects())},
            "redundant_leg": {
                "statusword": self.epos2.statusword,
                "operation_enabled": self.epos2.statusword & 0x6F == 0x27,
                "velocity_demand": self.epos2.velocity_demand,
                **self._heartbeat_losses(),
            },
            "hexapod": {
                "state": self.hexapod.controller_state,
                "counters": dict(self.hexapod.counters),
            },
        }

    def _heartbeat_losses(self) -> dict[str, Any]:
        """Over CANopen: each time the drive's heartbeat consumer acted, and on what."""
        if not isinstance(self.link, CanopenBus):
            return {}
        return {"heartbeat_losses": [asdict(loss) for loss in self.link.losses]}

    def close(self) -> None:
        self.hexapod.stop()
        self.load_cell.close()
        self.link.close()
