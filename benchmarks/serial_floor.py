"""How long this machine leaves a serial stream silent: the floor under a stall timeout.

Two plain processes and nothing of the runtime: one writes a 20-byte frame to a pty every
``--period-ms`` (5, the load cell's 200 Hz), the other polls it every millisecond and
records the gap between frames that arrive and how late its own polls start; both under
SCHED_FIFO at ``--priority`` where permitted, beside ``--busy`` spinning processes. A
stall timeout on this machine must exceed the largest gap, or a run that lasts long
enough ends on a stalled sensor whatever the runtime does.

    python benchmarks/serial_floor.py --minutes 8
    python benchmarks/serial_floor.py --minutes 1 --busy 0 --json
"""

from __future__ import annotations

import argparse
import json
import os
import pty
import sys
import time
import tty

from stewart_apc_drivers.simulated_rig.soak import busy_neighbours

FRAME = b"x" * 20


def fifo(priority: int) -> str:
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        return "SCHED_FIFO"
    except OSError:
        return "SCHED_OTHER"


def write_frames(master: int, period: float, duration: float, priority: int) -> None:
    fifo(priority)
    due = time.perf_counter()
    end = due + duration
    while due < end:
        due += period
        wait = due - time.perf_counter()
        if wait > 0:
            time.sleep(wait)
        try:
            os.write(master, FRAME)
        except BlockingIOError:  # a serial line loses what nobody reads
            pass


def read_frames(slave: int, duration: float) -> tuple[list[float], list[float]]:
    gaps, lates = [], []
    last = due = time.perf_counter()
    end = last + duration
    while due < end:
        due += 0.001
        wait = due - time.perf_counter()
        if wait > 0:
            time.sleep(wait)
        now = time.perf_counter()
        lates.append(now - due)
        try:
            if os.read(slave, 4096):
                gaps.append(now - last)
                last = now
        except BlockingIOError:
            pass
    return gaps, lates


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--minutes", type=float, default=8.0)
    parser.add_argument("--period-ms", type=float, default=5.0, help="between frames")
    parser.add_argument("--busy", type=int, default=2, help="busy processes beside it")
    parser.add_argument("--priority", type=int, default=50)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    if args.minutes <= 0 or args.period_ms <= 0:
        parser.error("--minutes and --period-ms must be positive")
    duration = args.minutes * 60
    master, slave = pty.openpty()
    tty.setraw(slave)
    os.set_blocking(master, False)
    os.set_blocking(slave, False)
    with busy_neighbours(args.busy):
        writer = os.fork()
        if writer == 0:
            write_frames(master, args.period_ms * 1e-3, duration + 1.0, args.priority)
            os._exit(0)
        policy = fifo(args.priority)
        gaps, lates = read_frames(slave, duration)
        os.waitpid(writer, 0)
    if not gaps:
        print("no frame arrived", file=sys.stderr)
        return 1
    gaps.sort()
    lates.sort()
    result = {
        "minutes": args.minutes,
        "busy": args.busy,
        "realtime": policy,
        "frames": len(gaps),
        "gap_ms_p99": round(gaps[int(0.99 * (len(gaps) - 1))] * 1e3, 1),
        "gap_ms_largest": [round(g * 1e3, 1) for g in gaps[-5:][::-1]],
        "gaps_over_50ms": sum(g > 0.05 for g in gaps),
        "reader_late_ms_max": round(lates[-1] * 1e3, 1),
    }
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        for key, value in result.items():
            print(f"{key}: {value}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
