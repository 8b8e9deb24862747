"""Soak runs: the whole stack against the simulated rig beside busy neighbours.

:func:`busy_neighbours` starts CPU-bound processes (plain interpreters spinning) and stops
them; :func:`soak` runs one case of a rig file through :func:`run` against a freshly
started simulated rig and returns the figures a soak table reports. Used by
``benchmarks/soak_runtime.py`` and by the suite's one-minute soak.
"""

from __future__ import annotations

import contextlib
import copy
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from stewart_apc.runtime.loop import run
from stewart_apc.runtime.rig import rig_from_dict
from stewart_apc_drivers.simulated_rig.process import SimulatedRig, simulation_spec

SPIN = "while True: pass"


@contextlib.contextmanager
def busy_neighbours(count: int = 2) -> Iterator[list[subprocess.Popen[bytes]]]:
    """``count`` processes that each keep a core busy, for the duration."""
    processes = [subprocess.Popen([sys.executable, "-c", SPIN]) for _ in range(count)]
    try:
        yield processes
    finally:
        for process in processes:
            process.kill()
            process.wait()


def soak(
    rig_data: dict[str, Any], case: str, speed: float, rate_hz: float, duration: float
) -> dict[str, Any]:
    """One soak run: ``case`` ("hold" or a Section 5 load case) at ``speed`` times the
    paper's speed, at ``rate_hz``, for ``duration`` s. Returns the soak table's row."""
    data = copy.deepcopy(rig_data)
    data["rate_hz"] = rate_hz
    data.setdefault("trajectory", {}).update(
        case=case, set="experiment", duration_scale=1.0 / speed
    )
    rig = rig_from_dict(data, f"soak {case}")
    simulated = SimulatedRig(simulation_spec(rig))
    with tempfile.TemporaryDirectory(prefix="stewart-apc-soak-") as directory:
        try:
            summary = run(simulated.connect(rig), duration, Path(directory) / "soak.csv")
            devices = simulated.state()
        finally:
            simulated.close()
    data = summary.as_json()
    return {
        "case": case,
        "speed": speed,
        "rate_hz": rate_hz,
        "duration_s": duration,
        "outcome": data["outcome"],
        "ticks": summary.ticks,
        "overruns": summary.overruns,
        "late_us_p99": round(summary.jitter.p99_us, 1),
        "late_us_max": round(summary.jitter.max_us, 1),
        "ticks_below_threshold": data["ticks_below_threshold"],
        "ticks_in_danger_zone": data["ticks_in_danger_zone"],
        "preload_sign_changes": data["preload_sign_changes"],
        "oscillation_detections": data["oscillation_detections"],
        "min_leg_force_N": data["min_leg_force_N"],
        "faults": [f"{f['kind']}: {f['message']}" for f in summary.faults],
        "devices_disabled": not devices["redundant_leg"]["operation_enabled"]
        and devices["hexapod"]["state"] in ("DISABLED", "FAULT"),
        "realtime": summary.realtime.get("policy", ""),
    }
