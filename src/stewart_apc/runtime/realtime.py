"""Real-time footing for the loop: SCHED_FIFO and locked memory, where permitted.

:func:`request_realtime` asks the kernel for the FIFO policy at ``priority`` for the calling
thread (threads it starts afterwards inherit it: the driver cycle, the watchdogs) and locks
the process's memory (``mlockall``), so a page fault or a busy neighbour cannot delay a
tick. Either may be refused (no ``CAP_SYS_NICE``/``CAP_IPC_LOCK``, a container's zero
real-time budget): the run goes on and :class:`RealtimeReport` says what it got.
:func:`restore` puts the thread back as it was. Linux only; elsewhere nothing is asked.

The kernel lets real-time threads take only :func:`realtime_budget` of each CPU in each
period (``kernel.sched_rt_runtime_us`` of ``sched_rt_period_us``: 950 ms of every second by
default). Real-time threads that ask for more of one CPU are stopped for the rest of the
period while ordinary threads run there (on Linux 6.12 and later the fair server does
this): a gap of about 50 ms, longer than any stall timeout of the rig file. So everything
real-time on a machine must fit the budget together. Threads that stand for hardware with
a processor of its own (the simulated rig's devices) take no part of it:
:func:`request_device_priority` gives them the highest ordinary priority instead.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

MCL_CURRENT, MCL_FUTURE = 1, 2
#: s between the interpreter's forced hand-overs of its lock, for the loop's process and
#: the simulated rig's: at Python's default 5 ms a busy thread could delay a tick, or a
#: simulated device's answer, by as much.
SWITCH_INTERVAL = 0.0005


@dataclass(frozen=True, slots=True)
class RealtimeReport:
    policy: str  # "SCHED_FIFO" or "SCHED_OTHER"
    priority: int
    memory_locked: bool
    detail: str
    previous: tuple[int, int] = (0, 0)  # policy, priority before
    budget: float | None = None  # share of each CPU real-time threads may take

    def describe(self) -> str:
        got = f"{self.policy} priority {self.priority}" if self.priority else self.policy
        locked = "memory locked" if self.memory_locked else "memory not locked"
        line = f"real-time: {got}, {locked}" + (f" ({self.detail})" if self.detail else "")
        if self.policy == "SCHED_FIFO" and self.budget is not None:
            line += f"; real-time threads may take {self.budget:.0%} of each CPU"
        return line

    def as_dict(self) -> dict[str, Any]:
        return {
            "policy": self.policy,
            "priority": self.priority,
            "memory_locked": self.memory_locked,
            "detail": self.detail,
            "budget": self.budget,
        }


def realtime_budget() -> float | None:
    """The share of each CPU that real-time threads may take per period, from
    ``/proc/sys/kernel/sched_rt_runtime_us`` and ``sched_rt_period_us``; ``None`` where it
    is unlimited (a runtime of -1) or the kernel does not say."""
    try:
        runtime, period = (
            int(Path(f"/proc/sys/kernel/sched_rt_{name}_us").read_text())
            for name in ("runtime", "period")
        )
    except (OSError, ValueError):
        return None
    return None if runtime < 0 or period <= 0 else runtime / period


def request_realtime(priority: int, lock_memory: bool) -> RealtimeReport:
    """Ask for SCHED_FIFO at ``priority`` (0: do not ask) and, if ``lock_memory``, lock it.

    The memory is locked first: ``mlockall`` faults in every page the process maps (tens
    of milliseconds for the runtime, most of a second in a larger process), work that
    would otherwise run at real-time priority, ahead of every ordinary thread."""
    notes: list[str] = []
    if not hasattr(os, "sched_setscheduler"):
        return RealtimeReport("SCHED_OTHER", 0, False, "not supported on this system")
    previous = (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority)
    locked, lock_note = False, ""
    if lock_memory:
        libc = ctypes.CDLL(ctypes.util.find_library("c"), use_errno=True)
        if libc.mlockall(MCL_CURRENT | MCL_FUTURE) == 0:
            locked = True
        else:
            lock_note = f"mlockall refused: {os.strerror(ctypes.get_errno())}"
    policy, got = "SCHED_OTHER", 0
    if priority:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
            policy, got = "SCHED_FIFO", priority
        except OSError as error:
            notes.append(f"SCHED_FIFO refused: {error.strerror}")
    else:
        notes.append("not requested")
    if lock_note:
        notes.append(lock_note)
    return RealtimeReport(policy, got, locked, "; ".join(notes), previous, realtime_budget())


def request_device_priority(nice: int) -> RealtimeReport:
    """The ordinary policy at niceness ``nice`` (-20 is the highest) for the calling
    thread and the threads it starts afterwards: for stand-ins of hardware that has its
    own processor, which must not take the loop's real-time budget. A refused niceness
    leaves the thread as it is and says why in the report's ``detail``."""
    if not hasattr(os, "setpriority"):
        return RealtimeReport("SCHED_OTHER", 0, False, "not supported on this system")
    previous = (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority)
    if previous[0] == os.SCHED_FIFO:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    try:
        # Linux keeps a niceness per thread: this one, and those it starts later
        os.setpriority(os.PRIO_PROCESS, 0, nice)
        detail = f"nice {nice}"
    except OSError as error:
        got = os.getpriority(os.PRIO_PROCESS, 0)
        detail = f"nice {nice} refused: {error.strerror}; nice {got}"
    return RealtimeReport("SCHED_OTHER", 0, False, detail, previous, realtime_budget())


def restore(report: RealtimeReport) -> None:
    """Undo :func:`request_realtime` for the calling thread and the process's memory."""
    if report.memory_locked:
        ctypes.CDLL(ctypes.util.find_library("c"), use_errno=True).munlockall()
    if report.policy == "SCHED_FIFO":
        policy, priority = report.previous
        os.sched_setscheduler(0, policy, os.sched_param(priority))
