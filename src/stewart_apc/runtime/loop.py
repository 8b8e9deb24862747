"""The fixed-rate control loop: the control tick against the rig's drivers.

Per tick: read the load cell, the hexapod's telemetry and the redundant leg's newest state;
take the desired state from the trajectory; run :class:`ControlTick` (dynamics model,
strategy, Eq. 22); write the leg set-points and the redundant leg's velocity; log the tick.
Any :class:`DriverFault`, a stale sensor (the drivers raise it) or an infeasible tick ends
the loop in the safe state; so does the end of the run.
"""

from __future__ import annotations

import contextlib
import gc
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from stewart_apc_drivers.hexapod.values import LegLengthCommand

from stewart_apc.control_tick import ControlTick, Desired, Measurement, TickOutput, solve_preload
from stewart_apc.drivers import load_driver
from stewart_apc.drivers.base import Driver
from stewart_apc.drivers.faults import DriverFault
from stewart_apc.drivers.values import VelocityCommand
from stewart_apc.dynamics import make_model
from stewart_apc.kinematics import leg_geometry
from stewart_apc.preload import Status, load_strategy
from stewart_apc.runtime.driver_cycle import DriverCycle
from stewart_apc.runtime.rig import ROLES, Rig
from stewart_apc.runtime.safe_state import SafeStateReport, enter_safe_state
from stewart_apc.runtime.schedule import FixedRateSchedule, Jitter
from stewart_apc.runtime.tick_log import TickLog
from stewart_apc.sim.force_tracking import leg_parameters
from stewart_apc.timeseries import WRENCH_COLUMNS
from stewart_apc.trajectories import platform_trajectory

COLUMNS = [
    "tick",
    "t_s",
    "late_us",
    "compute_us",
    "phase",
    "status",
    "margin_N",
    "measured_margin_N",
    "preload_command_N",
    "preload_N",
    "ballscrew_target_m",
    "ballscrew_m",
    "velocity_command_m_s",
    *WRENCH_COLUMNS,
    *(f"leg_{i}_N" for i in range(1, 7)),
    *(f"length_{i}_m" for i in range(1, 7)),
    "hexapod_state",
]
SWITCH_INTERVAL = 0.0005  # s; the default 5 ms lets a busy thread delay a tick by as much


class StartupFault(RuntimeError):
    """A driver could not be brought up; every driver was closed again (drives disabled)."""

    def __init__(self, role: str, fault: DriverFault):
        self.role = role
        self.fault = fault
        super().__init__(f"drivers.{role}: {type(fault).__name__}: {fault}")


@dataclass(frozen=True)
class RunSummary:
    ticks: int
    rate_hz: float
    overruns: int
    jitter: Jitter
    min_margin: float | None
    faults: list[dict[str, Any]]
    final_state: SafeStateReport
    log: str
    counters: dict[str, int]

    def as_json(self) -> dict[str, Any]:
        return {
            "ticks": self.ticks,
            "rate_hz": self.rate_hz,
            "overruns": self.overruns,
            "jitter_us_p99": self.jitter.p99_us,
            "min_margin": None if self.min_margin is None else round(self.min_margin, 3),
            "faults": self.faults,
            "final_state": self.final_state.as_dict(),
            "log": self.log,
        }


@dataclass(frozen=True, slots=True)
class TickView:
    """What a live display shows of one tick."""

    tick: int
    t: float
    late_us: float
    margin: float
    preload: float
    preload_command: float
    status: str


def open_drivers(rig: Rig, ports: dict[str, Any] | None) -> dict[str, Driver]:
    """Build, configure and activate the drivers (the load cell stays inactive: a sensor).

    On any fault every driver built so far is closed, which disables what was enabled,
    and :class:`StartupFault` names the role.
    """
    drivers: dict[str, Driver] = {}
    try:
        for role in ROLES:
            table = dict(rig.drivers[role])
            if ports is not None:
                table["port"] = ports[role]
            drivers[role] = load_driver(table["driver"], table)
        role = ""
        for role in ("load_cell", "hexapod", "redundant_leg"):
            drivers[role].configure()
        for role in ("hexapod", "redundant_leg"):
            drivers[role].activate()
    except DriverFault as fault:
        close_drivers(drivers)
        raise StartupFault(role, fault) from fault
    except BaseException:
        close_drivers(drivers)
        raise
    return drivers


def close_drivers(drivers: dict[str, Driver]) -> None:
    for driver in drivers.values():
        with contextlib.suppress(DriverFault):
            driver.close()


def run(
    rig: Rig,
    duration: float,
    log_path: str | Path,
    ports: dict[str, Any] | None = None,
    on_tick: Callable[[TickView], None] | None = None,
) -> RunSummary:
    """Run the rig for ``duration`` seconds; always ends with the drives disabled."""
    # Build and warm the tick before any drive is enabled: a first call that compiles or
    # allocates must not eat into a watchdog's time.
    tick = control_tick(rig)
    drivers = open_drivers(rig, ports)
    switch = sys.getswitchinterval()
    gc_was_enabled = gc.isenabled()
    try:
        sys.setswitchinterval(SWITCH_INTERVAL)
        # A collection mid-tick costs milliseconds; the tick allocates little, so it waits.
        gc.disable()
        return _run(rig, duration, Path(log_path), drivers, tick, on_tick)
    finally:
        sys.setswitchinterval(switch)
        if gc_was_enabled:
            gc.enable()
        close_drivers(drivers)


def control_tick(rig: Rig) -> ControlTick:
    """The rig's control tick, run once at home so the first real tick is a warm one."""
    platform = rig.platform
    tick = ControlTick(
        make_model(rig.model, platform),
        load_strategy(rig.strategy, **rig.strategy_options),
        platform.limits,
        leg_parameters(platform, rig.params),
        1.0 / rig.rate_hz,
        rig.position_gain,
        float(rig.drivers["redundant_leg"]["max_velocity"]),
    )
    zero = np.zeros((1, 6))
    affine = tick.model.affine(platform.home[None], zero, zero, zero)
    solve_preload(tick.strategy, affine.a[0], affine.B[0], platform.limits, None, "auto")
    return tick


def _run(rig, duration, log_path, drivers, tick, on_tick) -> RunSummary:
    platform, rate = rig.platform, rig.rate_hz
    hexapod, leg, load_cell = drivers["hexapod"], drivers["redundant_leg"], drivers["load_cell"]
    n = max(1, round(duration * rate))
    t = np.arange(n) / rate
    if rig.case is None:
        pose = np.broadcast_to(platform.home, (n, 6))
        twist = accel = np.zeros((n, 6))
    else:
        pose, twist, accel = platform_trajectory(
            platform, rig.case, np.minimum(t, rig.case.duration)
        )
    lengths = leg_geometry(platform, pose).lengths
    change = lengths[:, 6] - lengths[0, 6]
    setpoints = [LegLengthCommand(tuple(row)) for row in lengths[:, :6].tolist()]

    cycle = DriverCycle(
        leg,
        float(rig.drivers["redundant_leg"].get("cycle_hz", 100.0)),
        VelocityCommand(0.0),
        float(rig.drivers["redundant_leg"].get("stale_timeout", 0.1)),
    )
    telemetry = hexapod.read()
    cycle.start()
    actuator = cycle.latest()
    tick.start(telemetry.load_stud, float(change[0]))
    # The ballscrew in the force loop's frame: spring compression plus leg length change.
    offset = actuator.position - tick.target

    log = TickLog(log_path, COLUMNS)
    faults: list[dict[str, Any]] = []
    late_s: list[float] = []
    margins: list[float] = []
    state, reason = "completed", f"ran {duration:g} s"
    schedule = FixedRateSchedule(rate)
    last: dict[str, Any] = {"telemetry": telemetry, "actuator": actuator}

    def log_row(phase, out: TickOutput | None, telemetry, late, compute, preload_command):
        status = out.solution.status.value if out else ""
        actuator = last["actuator"]
        wrench = last.get("wrench", (math.nan,) * 6)
        forces = out.measured_forces.tolist() if out else [math.nan] * 6
        log.write(
            [
                log.rows,
                f"{time.perf_counter() - schedule.start:.6f}",
                f"{late * 1e6:.1f}",
                f"{compute * 1e6:.1f}",
                phase,
                status,
                f"{out.solution.margin:.3f}" if out else "",
                f"{out.measured_margin:.3f}" if out else "",
                f"{preload_command:.3f}",
                f"{telemetry.load_stud:.3f}",
                f"{tick.target:.7f}",
                f"{actuator.position - offset:.7f}",
                f"{out.velocity:.6f}" if out else "",
                *(f"{w:.3f}" for w in wrench),
                *(f"{f:.3f}" for f in forces),
                *(f"{x:.7f}" for x in telemetry.leg_lengths),
                telemetry.state.name,
            ]
        )

    try:
        while schedule.index < n:
            late = schedule.wait()
            k = min(schedule.index - 1, n - 1)
            started = time.perf_counter()
            try:
                wrench = np.asarray(load_cell.read().wrench)
                telemetry = hexapod.read()
                actuator = cycle.latest()
                last.update(telemetry=telemetry, actuator=actuator, wrench=wrench.tolist())
                desired = Desired(pose[k], twist[k], accel[k], float(change[k]))
                measurement = Measurement(
                    time.monotonic(),
                    wrench,
                    np.array([telemetry.load_stud]),
                    actuator.position - offset,
                )
                out = tick(desired, measurement)
                hexapod.write(setpoints[k])
            except DriverFault as fault:
                faults.append(_fault(k, fault))
                state, reason = "safe", f"{type(fault).__name__}: {fault}"
                break
            cycle.command(VelocityCommand(out.velocity))
            compute = time.perf_counter() - started
            late_s.append(late)
            margins.append(out.measured_margin)
            preload_command = float(out.solution.preload[0])
            log_row("run", out, telemetry, late, compute, preload_command)
            if on_tick is not None:
                on_tick(
                    TickView(
                        k,
                        k / rate,
                        late * 1e6,
                        out.measured_margin,
                        telemetry.load_stud,
                        preload_command,
                        out.solution.status.value,
                    )
                )
            if out.solution.status is Status.INFEASIBLE:
                faults.append(
                    {
                        "tick": k,
                        "kind": "Infeasible",
                        "message": f"no preload keeps legs 1-6 in the safe zone "
                        f"(violation {out.solution.violation_N:.1f} N)",
                    }
                )
                state, reason = "safe", "infeasible preload"
                break
        held = min(schedule.index - 1, n - 1)
        hold = Desired(pose[held], np.zeros(6), np.zeros(6), float(change[held]))

        def ramp_row(phase, telemetry, target):
            last["telemetry"] = telemetry
            log_row(phase, None, telemetry, 0.0, 0.0, target)

        report = enter_safe_state(
            state,
            reason,
            hexapod,
            cycle,
            tick,
            hold,
            offset,
            rate,
            rig.safe_preload,
            rig.safe_ramp,
            rig.safe_timeout,
            ramp_row,
            lambda telemetry: LegLengthCommand(telemetry.leg_lengths),
        )
    finally:
        cycle.stop()
        log.close()
    counters = getattr(hexapod, "counters", {})
    return RunSummary(
        ticks=len(late_s),
        rate_hz=rate,
        overruns=schedule.overruns,
        jitter=Jitter.of(late_s),
        min_margin=min(margins) if margins else None,
        faults=faults,
        final_state=report,
        log=str(log_path),
        counters=dict(counters),
    )


def _fault(tick: int, fault: DriverFault) -> dict[str, Any]:
    return {"tick": tick, "kind": type(fault).__name__, "message": str(fault)}
