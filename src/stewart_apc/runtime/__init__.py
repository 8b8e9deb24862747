"""The real-time runtime: the control tick at a fixed rate against the rig's drivers, behind
a preflight, a backlash guard and a safe state that every exit goes through
(``docs/runtime-safety.md``).

A rig file (``docs/rig-toml.md``) is read and checked whole into a :class:`Rig`
(:func:`load_rig`, :func:`rig_from_dict`); :func:`run` runs it and returns a
:class:`RunSummary` whose outcome maps to the exit codes of :data:`EXIT_CODES` (each
explained in :data:`EXIT_MEANINGS`); the preflight checks a rig file without enabling
anything, one :class:`Check` per row of its report. A rig file's
``[simulation]`` starts simulated devices through a plugin of the
``stewart_apc.rig_simulators`` group (:class:`RigSimulator`). The parts: the
absolute-deadline schedule (:class:`FixedRateSchedule`, its :class:`Jitter`), the guard of
what the product exists for (:class:`BacklashGuard`), the tick log written row by row
(:class:`TickLog`, columns :data:`COLUMNS`, one :class:`TickRecord` a tick), what a live
display shows of a tick (:class:`TickView`), the safe state's settings and report, and the
real-time scheduling the process asks for (:func:`request_realtime`). The drivers are
brought up in order and down on every way out (:class:`StartupFault`,
:class:`EnableTimeout`), held by role in :class:`RigDrivers`. :func:`tune_rig` runs the rig
with an excitation and identifies its redundant-leg loop (:class:`TuneReport`, its Bode
plot :func:`plot_bode`), and :func:`set_table_values` writes gains into a rig file's text
(``docs/tune.md``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from stewart_apc.lazy_exports import lazy_exports

if TYPE_CHECKING:
    from stewart_apc.exit_codes import EXIT_CODES, EXIT_MEANINGS
    from stewart_apc.runtime.backlash_guard import (
        BacklashFault,
        BacklashGuard,
        GuardSettings,
        GuardStats,
    )
    from stewart_apc.runtime.loop import run
    from stewart_apc.runtime.preflight import Check
    from stewart_apc.runtime.realtime import (
        SWITCH_INTERVAL,
        RealtimeReport,
        realtime_budget,
        request_device_priority,
        request_realtime,
    )
    from stewart_apc.runtime.rig import Rig, RigFile, SimulationTable, load_rig, rig_from_dict
    from stewart_apc.runtime.rig_drivers import RigDrivers
    from stewart_apc.runtime.rig_edit import set_table_values, unified_diff
    from stewart_apc.runtime.rig_simulator import RigSimulator, RunningRig
    from stewart_apc.runtime.safe_state import SafeStateReport, SafeStateSettings
    from stewart_apc.runtime.schedule import FixedRateSchedule, Jitter
    from stewart_apc.runtime.startup import EnableTimeout, StartupFault
    from stewart_apc.runtime.stop import StopRequest
    from stewart_apc.runtime.tick_log import LogWriteError, TickLog
    from stewart_apc.runtime.tick_loop import RunSummary, TickView
    from stewart_apc.runtime.tick_row import COLUMNS, TickRecord
    from stewart_apc.runtime.tune import (
        MarginsBothWays,
        TuneAborted,
        TunePlan,
        TuneReport,
        plan_tune,
        tune_rig,
    )
    from stewart_apc.runtime.tune_plot import bode_figure, plot_bode
else:
    __getattr__, __dir__ = lazy_exports(__name__, __file__)

__all__ = [
    "COLUMNS",
    "EXIT_CODES",
    "EXIT_MEANINGS",
    "SWITCH_INTERVAL",
    "BacklashFault",
    "BacklashGuard",
    "Check",
    "EnableTimeout",
    "FixedRateSchedule",
    "GuardSettings",
    "GuardStats",
    "Jitter",
    "LogWriteError",
    "MarginsBothWays",
    "RealtimeReport",
    "Rig",
    "RigDrivers",
    "RigFile",
    "RigSimulator",
    "RunSummary",
    "RunningRig",
    "SafeStateReport",
    "SafeStateSettings",
    "SimulationTable",
    "StartupFault",
    "StopRequest",
    "TickLog",
    "TickRecord",
    "TickView",
    "TuneAborted",
    "TunePlan",
    "TuneReport",
    "bode_figure",
    "load_rig",
    "plan_tune",
    "plot_bode",
    "realtime_budget",
    "request_device_priority",
    "request_realtime",
    "rig_from_dict",
    "run",
    "set_table_values",
    "tune_rig",
    "unified_diff",
]
