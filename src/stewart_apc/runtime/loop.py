"""A run of the rig: the fixed-rate control loop against its drivers, from start to end.

What can be checked before a drive is enabled is checked first: the duration, the safe
state's settings, the force loop's stability, the tick itself (built and run once), the
whole trajectory (computed), the log file (opened). Then the drivers are brought up
(:mod:`.startup`), the ticks run (:class:`~.tick_loop.TickLoop`: per tick, read the load
cell, the hexapod's telemetry and the redundant leg's newest state, run
:class:`ControlTick`, write the set-points, log the row) and every way out ends in the safe
state (:mod:`.safe_state`): a :class:`DriverFault` or a stale sensor (the drivers raise
it), an infeasible tick, any other exception in the tick (the log writer's included), an
operator's SIGINT/SIGTERM/SIGHUP (:mod:`.stop`), and the end of the run. Last, every
driver is disabled, confirmed and closed, whatever happened before.
"""

from __future__ import annotations

import gc
import math
import sys
from collections.abc import Callable
from dataclasses import replace
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from stewart_apc.arrays import FloatArray
from stewart_apc.control.control_tick import ControlTick, solve_preload
from stewart_apc.control.forecast import WrenchForecast
from stewart_apc.control.redundant_leg import leg_parameters
from stewart_apc.dynamics import make_model
from stewart_apc.errors import InputError
from stewart_apc.preload.problem import PreloadPreview
from stewart_apc.preload.registry import load_strategy
from stewart_apc.preload.safe_zone import redundant_ranges
from stewart_apc.runtime.log_writer import ThreadedLog
from stewart_apc.runtime.realtime import (
    SWITCH_INTERVAL,
    RealtimeReport,
    request_realtime,
    restore,
)
from stewart_apc.runtime.rig import Rig
from stewart_apc.runtime.rig_drivers import leg_settings
from stewart_apc.runtime.safe_state import SafeStateSettings
from stewart_apc.runtime.setpoints import Setpoints
from stewart_apc.runtime.startup import open_drivers, shut_down
from stewart_apc.runtime.stop import StopRequest, stop_on_signals
from stewart_apc.runtime.tick_log import TickLog
from stewart_apc.runtime.tick_loop import RunSummary, TickLoop, TickView
from stewart_apc.runtime.tick_row import COLUMNS
from stewart_apc.timeseries import LogMeta

if TYPE_CHECKING:
    from stewart_apc.control.loop_analysis import LoopMargins
    from stewart_apc.control.redundant_leg import RedundantLegParams
    from stewart_apc.model.description import Platform

MAX_DURATION = 7 * 24 * 3600.0  # s; longer is a typo (the log would fill any disk first)


def check_duration(duration: float) -> float:
    if not (isinstance(duration, int | float) and 0 < duration <= MAX_DURATION):
        raise InputError("--duration", duration, f"must lie in (0, {MAX_DURATION:g}] s")
    return float(duration)


def rig_loop_margins(rig: Rig, delay_scale: float = 1.0) -> LoopMargins:
    """The margins of the rig's redundant-leg loop at ``delay_scale`` times the measured
    delay (docs/loop-analysis.md)."""
    from stewart_apc.control.loop_analysis import runtime_loop_margins

    return runtime_loop_margins(*_loop_of(rig), delay_scale=delay_scale)


def _loop_of(rig: Rig) -> tuple[Platform, RedundantLegParams, float, float, float]:
    """The rig's platform, leg parameters, rate, position gain and drive cycle, as the
    loop analysis takes them."""
    return rig.platform, rig.params, rig.rate_hz, rig.position_gain, leg_settings(rig).cycle_hz


def check_loop_stable(rig: Rig) -> None:
    """Refuse gains whose redundant-leg loop the loop model calls unstable at the measured
    delay (docs/loop-analysis.md): such a loop oscillates the preload into backlash. The
    poles decide; the margins are computed only to say why."""
    from stewart_apc.control.loop_analysis import runtime_loop_stable

    if not runtime_loop_stable(*_loop_of(rig)):
        margins = rig_loop_margins(rig)
        raise InputError(
            "force_control.position_gain",
            rig.position_gain,
            f"the redundant-leg loop is unstable with these gains ({margins.describe()}); "
            "set force_control.allow_unstable_gains = true only to study the guard",
        )


def safe_settings(rig: Rig) -> SafeStateSettings:
    """The safe state's settings; the allowed interval is the redundant range holding the
    safe preload (:class:`InputError` when none does)."""
    for lo, hi in redundant_ranges(rig.platform.limits):
        if lo <= rig.safe_preload <= hi:
            return SafeStateSettings(
                rig.safe_preload, (lo, hi), rig.safe_ramp, rig.safe_timeout, rig.disable_timeout
            )
    raise InputError(
        "safe_state.preload_N",
        rig.safe_preload,
        f"outside the redundant leg's range {redundant_ranges(rig.platform.limits)} N",
    )


def run(
    rig: Rig,
    duration: float,
    log_path: str | Path,
    on_tick: Callable[[TickView], None] | None = None,
    stop: StopRequest | None = None,
    on_start: Callable[[RealtimeReport], None] | None = None,
    feed: Callable[[list[str]], None] | None = None,
    preload: FloatArray | None = None,
) -> RunSummary:
    """Run the rig for ``duration`` seconds; every way out ends with the drives disabled.

    SIGINT, SIGTERM and SIGHUP (when called from the main thread) end the run through the
    safe state, as does ``stop`` when its owner sets it. ``on_start`` hears what real-time
    footing the loop got, once the drives are enabled. ``feed`` (a live view) gets the
    newest log row about 30 times a second, from the log's writer thread. ``preload``
    prescribes the redundant leg's preload set-point of each tick (N) in place of the
    strategy's (the tune's excitation, :mod:`.tune`); the guard and the safe state act as in
    any run.
    """
    duration = check_duration(duration)
    settings = safe_settings(rig)
    if not rig.allow_unstable_gains:
        check_loop_stable(rig)
    # Build and warm the tick before any drive is enabled: a first call that compiles or
    # allocates must not eat into a watchdog's time.
    tick = control_tick(rig)
    # The whole trajectory is computed before the drives are enabled: at 1 kHz a load case
    # takes longer than the controller's hold timeout.
    setpoints = replace(
        Setpoints.of(rig, max(1, round(duration * rig.rate_hz)), tick.strategy.preview_length()),
        preload=preload,
    )
    started = datetime.now(UTC).isoformat(timespec="milliseconds")
    meta = LogMeta.of("run", rig.platform, rig.rate_hz, started)
    log = ThreadedLog(TickLog(log_path, COLUMNS, metadata=meta.as_dict()), feed=feed)
    stop = StopRequest() if stop is None else stop
    # Asked for before any thread starts, so that the driver cycle and the watchdogs
    # inherit it.
    realtime = request_realtime(rig.realtime_priority, rig.lock_memory)
    if realtime.policy == "SCHED_FIFO":
        # Below the loop, but above every ordinary process: a writer preempted while it
        # holds the interpreter lock would stall the loop (priority inversion).
        log.set_priority(max(1, realtime.priority - 1))
    with stop_on_signals(stop):
        try:
            drivers = open_drivers(rig, rig.disable_timeout)
        except BaseException:
            log.close()
            restore(realtime)
            if log.rows == 0:
                Path(log_path).unlink(missing_ok=True)
            raise
        if on_start is not None:
            on_start(realtime)
        switch = sys.getswitchinterval()
        gc_was_enabled = gc.isenabled()
        try:
            sys.setswitchinterval(SWITCH_INTERVAL)
            # A collection mid-tick costs milliseconds; the tick allocates little, so it waits.
            gc.disable()
            loop = TickLoop(rig, drivers, tick, setpoints, log, realtime, settings)
            summary = loop.run(duration, stop, on_tick)
            return replace(summary, realtime=realtime.as_dict())
        finally:
            try:
                # Disabled and confirmed before a collection may pause the process again.
                shut_down(drivers, rig.disable_timeout)
            finally:
                sys.setswitchinterval(switch)
                if gc_was_enabled:
                    gc.enable()
                log.close()
                restore(realtime)


def control_tick(rig: Rig) -> ControlTick:
    """The rig's control tick, run once at home so the first real tick is a warm one (with
    a preview of the home pose held, when its strategy plans ahead)."""
    platform = rig.platform
    strategy = load_strategy(rig.strategy, **rig.strategy_options)
    ahead = strategy.preview_length()
    tick = ControlTick(
        make_model(rig.model, platform),
        strategy,
        platform.limits,
        leg_parameters(platform, rig.params),
        1.0 / rig.rate_hz,
        rig.position_gain,
        leg_settings(rig).max_velocity,
        **rig.conditioning,
        forecast=wrench_forecast(rig, ahead) if ahead else None,
    )
    zero = np.zeros((1 + ahead, 6))
    home = np.repeat(platform.home[None], 1 + ahead, axis=0)
    affine = tick.model.affine(home, zero, zero, zero)
    preview = PreloadPreview(affine.a[1:], affine.B[1:]) if ahead else None
    solve_preload(tick.strategy, affine.a[0], affine.B[0], platform.limits, None, "auto", preview)
    return tick


def wrench_forecast(rig: Rig, length: int) -> WrenchForecast:
    """The wrench forecast of a planning strategy's preview on the rig, which knows the
    trajectory but not the specimen: the last cycle of a load case of several cycles,
    else the current wrench held."""
    case = rig.case
    if case is None:
        return WrenchForecast(length, 0, 0)
    period = round(rig.rate_hz / case.frequency) if case.cycles > 1 else 0
    return WrenchForecast(length, period, math.ceil(case.duration * rig.rate_hz))
