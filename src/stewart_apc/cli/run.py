"""``stewart-apc run``: the controller on a rig (or the simulated one) at a fixed rate."""

from __future__ import annotations

import argparse
import contextlib
import math
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeAlias

from stewart_apc.cli import example_epilog
from stewart_apc.cli.common import (
    Subparsers,
    add_rig_argument,
    print_json,
    stopping_on_signals,
)
from stewart_apc.errors import InputError
from stewart_apc.exit_codes import EXIT_CODES, exit_help

if TYPE_CHECKING:
    from collections.abc import Callable

    from rich.table import Table

    from stewart_apc.runtime.preflight import Check
    from stewart_apc.runtime.realtime import RealtimeReport
    from stewart_apc.runtime.rig import Rig
    from stewart_apc.runtime.stop import StopRequest
    from stewart_apc.runtime.tick_loop import RunSummary, TickView

    Feed: TypeAlias = Callable[[list[str]], None]

DISPLAY_HZ = 10.0  # redrawing at the loop rate would cost more than the tick
ROW_INTERVAL = 1.0  # s of run between the plain rows printed where there is no terminal
CELL_WIDTH = 7
HEADINGS = (
    "t (s)",
    "preload (N)",
    "command (N)",
    "min leg (N)",
    "below f_bt",
    "danger",
    "sign changes",
    "min margin (N)",
    "late (us)",
    "status",
)


def register(sub: Subparsers) -> None:
    p = sub.add_parser(
        "run",
        help="run the preload controller on a rig at a fixed rate",
        description="Run the control tick (dynamics model, preload strategy, Eq. 22 force "
        "control) against the drivers of a rig TOML. A rig with a [simulation] table starts "
        "simulated peers on this machine. A preflight checks the whole rig file, the log "
        "path, the ports and the peers before any drive is enabled. Every way out (the end "
        "of the run, a driver fault, a stale sensor, an infeasible tick, SIGINT, SIGTERM, "
        "SIGHUP) ends in the safe state: legs held, preload ramped to its safe value, drives "
        "disabled and the disable read back from each device. A second SIGINT during the "
        "ramp skips to the disable. Every tick goes to a CSV log.",
        epilog=exit_help()
        + "\n"
        + example_epilog(
            "stewart-apc run --check",
            "stewart-apc run --duration 30",
            "stewart-apc run --duration 5 --rate 1000 --json",
            "stewart-apc rig new --simulated -o my-rig.toml",
            "stewart-apc run --config my-rig.toml --duration 10",
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_rig_argument(p)
    p.add_argument("--duration", type=float, default=30.0, help="run length, s (default 30)")
    p.add_argument("--rate", type=float, help="loop rate, Hz (overrides the rig's rate_hz)")
    p.add_argument("--log", help="tick log CSV (default runs/run-<time>.csv)")
    p.add_argument(
        "--json", action="store_true", help="print the summary (or the checks) as JSON, no display"
    )
    p.add_argument(
        "--mcap",
        metavar="FILE",
        help="also write the log as MCAP for Foxglove and the ROS 2 tools, once the run ended "
        "(the mcap extra; stewart-apc export does it for any log)",
    )
    p.add_argument(
        "--view",
        action="store_true",
        help="open the meshcat view of the run while it runs (its URL on stderr), fed from "
        "the log's writer thread about 30 times a second",
    )
    p.add_argument(
        "--check",
        action="store_true",
        help="run the preflight alone and print one row per check, passed or failed with the "
        "reason: the rig file, each device's port and the key file, each device configured "
        "(every one, even after one failed), the drive-side protection, the safe state, the "
        "loop margins, the tick, real-time, the log; no drive is enabled; exit 2 if any failed",
    )
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    return stopping_on_signals(lambda stop: _main(args, stop))


def _main(args: argparse.Namespace, stop: StopRequest) -> int:
    from stewart_apc.runtime.loop import check_duration, run
    from stewart_apc.runtime.preflight import check_log_path, preflight
    from stewart_apc.runtime.rig import load_rig
    from stewart_apc.runtime.rig_simulator import simulated_devices
    from stewart_apc.runtime.startup import StartupFault

    duration = check_duration(args.duration)
    if args.rate is not None and not 1.0 <= args.rate <= 1000.0:
        raise InputError("--rate", args.rate, "must lie in [1, 1000] Hz")
    log = Path(args.log or f"runs/run-{time.strftime('%Y%m%d-%H%M%S')}.csv")
    rate = None if args.rate is None else float(args.rate)
    if args.check:
        return _print_checks(preflight(args.config, log, rate), args.json)
    rig = load_rig(args.config, rate)
    check_log_path(log)
    if args.mcap:
        _check_mcap(args.mcap)
    try:
        with contextlib.ExitStack() as scope:
            rig = scope.enter_context(simulated_devices(rig, args.config))
            feed = None
            if args.view:
                from stewart_apc.viewer.live import LiveView

                live = scope.enter_context(LiveView(rig.platform, f"{rig.platform.name}: live"))
                print(f"stewart-apc run: live view at {live.web_url}", file=sys.stderr, flush=True)
                feed = live.feed
            if args.json:
                summary = run(rig, duration, log, stop=stop, on_start=_say, feed=feed)
            else:
                summary = _run_with_display(rig, duration, log, stop, feed)
    except StartupFault as fault:
        print(f"stewart-apc run: error: {fault} (no drive left enabled)", file=sys.stderr)
        return EXIT_CODES["bad_input"]
    data = summary.as_json()
    if args.mcap:
        from stewart_apc.timeseries import read_log, write_mcap

        # After the run, from the log on disk: nothing of it weighs on a tick.
        data["mcap"] = str(write_mcap(read_log(log), args.mcap))
    if args.json:
        print_json(data)
    else:
        _print_summary(data)
    if summary.outcome == "unconfirmed":
        print(
            "stewart-apc run: SAFE STATE NOT CONFIRMED: "
            + ", ".join(f"{role} {text}" for role, text in data["final_state"]["drives"].items()),
            file=sys.stderr,
        )
    return summary.exit_code


def _check_mcap(text: str) -> None:
    """``--mcap``: a file that can be written, and the extra that writes it."""
    import importlib.util

    from stewart_apc.cli.common import output_path
    from stewart_apc.errors import needs

    output_path(text, "--mcap", (".mcap",))
    for module in ("mcap", "mcap_ros2"):
        if importlib.util.find_spec(module) is None:
            raise InputError("--mcap", text, needs(module))


def _say(report: RealtimeReport) -> None:
    print(f"stewart-apc run: {report.describe()}", file=sys.stderr)


def _print_checks(checks: list[Check], as_json: bool) -> int:
    """The report on stdout, one line on stderr per failed check; exit 2 if any failed."""
    from rich.console import Console
    from rich.markup import escape

    failed = [check for check in checks if not check.passed]
    if as_json:
        print_json({"passed": not failed, "checks": [check.as_dict() for check in checks]})
    else:
        console = Console(highlight=False, soft_wrap=True)
        width = max(len(check.name) for check in checks)
        for check in checks:
            mark = "[green]✓[/green]" if check.passed else "[red]✗[/red]"
            # A failed row's error names its own check first: say it once.
            found = check.found if check.passed else check.found.removeprefix(f"{check.name} = ")
            console.print(f"{mark} {escape(check.name.ljust(width))}  {escape(found)}")
        verdict = f"{len(failed)} of {len(checks)} checks failed" if failed else "preflight passed"
        console.print(f"{verdict}; no drive was enabled")
    for check in failed:
        print(f"stewart-apc run: error: {check.found}", file=sys.stderr)
    return EXIT_CODES["bad_input"] if failed else EXIT_CODES["completed"]


def _run_with_display(
    rig: Rig, duration: float, log: Path, stop: StopRequest, feed: Feed | None
) -> RunSummary:
    """The run with a live table on a terminal; elsewhere (a pipe, a file) a plain row
    every second, each whole, and no table at the end (the summary says it once)."""
    from rich.console import Console
    from rich.live import Live

    from stewart_apc.runtime.loop import run

    console = Console(stderr=True)
    if not console.is_terminal:
        return _run_with_rows(rig, duration, log, stop, feed)
    shown = {"next": 0.0}
    with Live(_panel(None, rig.rate_hz), console=console, refresh_per_second=DISPLAY_HZ) as live:

        def update(view: TickView) -> None:
            if view.t >= shown["next"]:
                shown["next"] = view.t + 1.0 / DISPLAY_HZ
                live.update(_panel(view, rig.rate_hz))

        return run(rig, duration, log, on_tick=update, stop=stop, on_start=_say, feed=feed)


def _run_with_rows(
    rig: Rig, duration: float, log: Path, stop: StopRequest, feed: Feed | None
) -> RunSummary:
    from stewart_apc.runtime.loop import run

    widths = [max(len(heading), CELL_WIDTH) for heading in HEADINGS]
    shown = {"next": 0.0}

    def line(cells: list[str]) -> None:
        text = "  ".join(cell.rjust(width) for cell, width in zip(cells, widths, strict=True))
        print(text, file=sys.stderr, flush=True)

    def update(view: TickView) -> None:
        if view.t >= shown["next"]:
            if shown["next"] == 0.0:
                line(list(HEADINGS))
            # The next row at the next whole interval of the run, so that a late tick
            # (the first one after the drives enable often is) does not move the rows
            # after it: the first tick's row, then one at each second.
            shown["next"] = (math.floor(view.t / ROW_INTERVAL) + 1) * ROW_INTERVAL
            line(_cells(view))

    return run(rig, duration, log, on_tick=update, stop=stop, on_start=_say, feed=feed)


def _panel(view: TickView | None, rate: float) -> Table:
    from rich.table import Table

    table = Table(title=f"stewart-apc run at {rate:g} Hz", show_header=True)
    for column in HEADINGS:
        table.add_column(column, justify="right")
    if view is not None:
        table.add_row(*_cells(view))
    return table


def _cells(view: TickView) -> list[str]:
    stats = view.stats
    return [
        f"{view.t:.2f}",
        f"{view.preload:.1f}",
        f"{view.preload_command:.1f}",
        _number(stats.min_leg_force_N),
        str(stats.ticks_below_threshold),
        str(stats.ticks_in_danger_zone),
        str(stats.preload_sign_changes),
        _number(stats.min_safe_zone_margin_N),
        f"{view.late_us:.0f}",
        view.status,
    ]


def _number(value: float | None) -> str:
    return "-" if value is None else f"{value:.1f}"


def _print_summary(data: dict[str, Any]) -> None:
    from rich.console import Console

    console = Console(highlight=False, soft_wrap=True)  # whole lines, on a terminal or not
    final = data["final_state"]
    console.print(
        f"{data['ticks']} ticks at {data['rate_hz']:g} Hz, {data['overruns']} overruns, "
        f"start lateness p99 {data['jitter_us_p99']:.0f} us, max {data['jitter_us_max']:.0f} us"
    )
    console.print(
        f"legs: lowest {_number(data['min_leg_force_N'])} N, "
        f"{data['ticks_below_threshold']} ticks below f_bt, "
        f"{data['ticks_in_danger_zone']} in the danger zone, lowest safe-zone margin "
        f"{_number(data['min_safe_zone_margin_N'])} N; redundant preload: "
        f"{data['preload_sign_changes']} sign changes, "
        f"{data['oscillation_detections']} oscillation detections"
    )
    if data["counters"]:  # the hexapod link's datagrams: taken, lost and each kind dropped
        console.print("link: " + ", ".join(f"{k} {v}" for k, v in data["counters"].items()))
    for fault in data["faults"]:
        console.print(f"fault at tick {fault['tick']}: {fault['kind']}: {fault['message']}")
    console.print(
        f"final state: {final['state']} ({final['reason']}); preload ramped: "
        f"{final['preload_ramped']}; drives: {final['drives']}; log: {data['log']}"
    )
    if "mcap" in data:
        console.print(f"mcap: {data['mcap']}")
    console.print(f"outcome: {data['outcome']}")
