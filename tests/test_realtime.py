"""Real-time footing, read back from the kernel's own view of each thread.

Linux keeps the policy and the niceness per thread, so every request here runs in a
thread of its own and is judged by ``/proc/self/task/<tid>/stat``, not by the report.
"""

import os
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from stewart_apc.runtime.realtime import (
    realtime_budget,
    request_device_priority,
    request_realtime,
    restore,
)

pytestmark = pytest.mark.skipif(not hasattr(os, "sched_setscheduler"), reason="Linux only")
SCHED_OTHER, SCHED_FIFO = 0, 1


def kernel_view(tid: int) -> tuple[int, int]:
    """(policy, nice) of thread ``tid``, fields 41 and 19 of its stat line."""
    stat = Path(f"/proc/self/task/{tid}/stat").read_text()
    fields = stat[stat.rindex(")") + 2 :].split()
    return int(fields[38]), int(fields[16])


def in_thread(body: Callable[[], Any]) -> Any:
    result: list[Any] = []
    thread = threading.Thread(target=lambda: result.append(body()))
    thread.start()
    thread.join()
    return result[0]


def fifo_permitted() -> bool:
    def probe() -> bool:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
        except OSError:
            return False
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        return True

    return bool(in_thread(probe))


def test_the_budget_is_the_kernels_runtime_over_its_period():
    files = Path("/proc/sys/kernel")
    runtime = int((files / "sched_rt_runtime_us").read_text())
    period = int((files / "sched_rt_period_us").read_text())
    assert realtime_budget() == (None if runtime < 0 else runtime / period)


@pytest.mark.skipif(not fifo_permitted(), reason="SCHED_FIFO not permitted here")
def test_a_granted_request_is_fifo_in_the_kernel_and_restore_undoes_it():
    def body() -> tuple[Any, ...]:
        tid = threading.get_native_id()
        report = request_realtime(7, lock_memory=False)
        during = kernel_view(tid), os.sched_getparam(0).sched_priority
        restore(report)
        return report, during, kernel_view(tid)

    report, (during, priority), after = in_thread(body)
    assert (report.policy, report.priority) == ("SCHED_FIFO", 7)
    assert during[0] == SCHED_FIFO and priority == 7
    assert after[0] == SCHED_OTHER
    if report.budget is not None:
        assert f"{report.budget:.0%} of each CPU" in report.describe()


@pytest.mark.skipif(not fifo_permitted(), reason="SCHED_FIFO not permitted here")
def test_a_device_thread_leaves_the_real_time_policy_it_inherited():
    """The simulated rig is started by a process that may already run real-time; its
    devices must take no part of the real-time budget, whatever they inherited."""

    def body() -> tuple[Any, ...]:
        tid = threading.get_native_id()
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(3))
        report = request_device_priority(-5)
        child: list[tuple[int, int]] = []
        started = threading.Thread(
            target=lambda: child.append(kernel_view(threading.get_native_id()))
        )
        started.start()
        started.join()
        return report, kernel_view(tid), child[0]

    report, own, child = in_thread(body)
    assert report.policy == "SCHED_OTHER" and report.detail == "nice -5"
    assert own == (SCHED_OTHER, -5)
    assert child == (SCHED_OTHER, -5)  # threads it starts afterwards inherit both


def test_a_refused_niceness_is_reported_and_leaves_the_thread_as_it_was():
    if os.geteuid() == 0:
        pytest.skip("root may take any niceness")

    def body() -> tuple[Any, ...]:
        return request_device_priority(-20), kernel_view(threading.get_native_id())

    report, (_, nice) = in_thread(body)
    assert report.detail.startswith("nice -20 refused")
    assert nice >= 0 and f"nice {nice}" in report.detail
