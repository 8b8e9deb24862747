"""The safe state: hold the platform, ramp the preload to its safe value, disable drives.

Reached on any driver fault, an infeasible tick, a stale sensor, or the end of the run.
The hexapod holds its legs at their last measured lengths; while the hexapod's load stud
and the redundant leg still answer, Eq. 22 keeps running on a preload ramp (``ramp_N_s``)
to ``safe_preload`` so that the legs stay loaded when the drives let go; then both drives
are disabled. Each step that cannot be done (a dead link) is skipped and reported, never
retried past ``timeout``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from stewart_apc.control_tick import ControlTick, Desired, Measurement
from stewart_apc.drivers.base import Driver, LifecycleState
from stewart_apc.drivers.faults import DriverFault
from stewart_apc.drivers.values import VelocityCommand
from stewart_apc.runtime.driver_cycle import DriverCycle
from stewart_apc.runtime.schedule import FixedRateSchedule

PRELOAD_TOLERANCE = 10.0  # N: close enough to the safe value to let the drives go


@dataclass(frozen=True, slots=True)
class SafeStateReport:
    state: str  # "completed" (end of run) or "safe" (after a fault or infeasible tick)
    reason: str
    preload_ramped: bool
    preload_N: float | None
    drives: dict[str, str]

    def as_dict(self) -> dict[str, Any]:
        return {
            "state": self.state,
            "reason": self.reason,
            "preload_ramped": self.preload_ramped,
            "preload_N": None if self.preload_N is None else round(self.preload_N, 2),
            "drives": self.drives,
        }


def enter_safe_state(
    state: str,
    reason: str,
    hexapod: Driver,
    cycle: DriverCycle,
    tick: ControlTick,
    hold: Desired,
    offset: float,
    rate_hz: float,
    safe_preload: float,
    ramp: float,
    timeout: float,
    log_row,
    hold_lengths_command,
) -> SafeStateReport:
    """Run the safe-state sequence; ``log_row(phase, telemetry, preload_command)`` logs a
    ramp tick, ``hold_lengths_command(telemetry)`` builds the hexapod's hold set-point."""
    preload, ramped = None, False
    try:
        preload, ramped = _ramp(
            hexapod,
            cycle,
            tick,
            hold,
            offset,
            rate_hz,
            safe_preload,
            ramp,
            timeout,
            log_row,
            hold_lengths_command,
        )
    except DriverFault as fault:
        reason = f"{reason}; ramp stopped: {type(fault).__name__}: {fault}"
    cycle.command(VelocityCommand(0.0))
    cycle.stop()
    drives = {"redundant_leg": _disable(cycle.driver), "hexapod": _disable(hexapod)}
    return SafeStateReport(state, reason, ramped, preload, drives)


def _ramp(
    hexapod, cycle, tick, hold, offset, rate_hz, safe_preload, ramp, timeout, log_row, hold_cmd
) -> tuple[float | None, bool]:
    if (
        hexapod.state is not LifecycleState.ACTIVE
        or cycle.driver.state is not LifecycleState.ACTIVE
    ):
        return None, False
    telemetry = hexapod.read()
    hexapod.write(hold_cmd(telemetry))
    cycle.latest()  # a drive that already faulted cannot ramp anything
    schedule = FixedRateSchedule(rate_hz)
    step = ramp / rate_hz
    target = telemetry.load_stud
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        schedule.wait()
        telemetry = hexapod.read()
        hexapod.write(hold_cmd(telemetry))
        actuator = cycle.latest()
        preload = telemetry.load_stud
        target += float(np.clip(safe_preload - target, -step, step))
        measurement = Measurement(
            time.monotonic(), np.zeros(6), np.array([preload]), actuator.position - offset
        )
        cycle.command(VelocityCommand(tick.command(target, preload, hold, measurement)))
        log_row("safe_state", telemetry, target)
        if target == safe_preload and abs(preload - safe_preload) < PRELOAD_TOLERANCE:
            return preload, True
    return preload, False


def _disable(driver: Driver) -> str:
    if driver.state is not LifecycleState.ACTIVE:
        return driver.state.value
    try:
        driver.deactivate()
    except DriverFault as fault:
        return f"unreachable ({type(fault).__name__}: {fault})"
    return "disabled"
