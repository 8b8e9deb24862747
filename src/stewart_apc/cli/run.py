"""``stewart-apc run``: the controller on a rig (or the simulated one) at a fixed rate."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from rich.console import Console
from rich.live import Live
from rich.table import Table

from stewart_apc.cli import example_epilog
from stewart_apc.cli.common import print_json
from stewart_apc.errors import InputError
from stewart_apc.runtime.loop import StartupFault, TickView, run
from stewart_apc.runtime.rig import load_rig
from stewart_apc.runtime.simulated_rig import SimulatedRig, simulation_spec

DISPLAY_HZ = 10.0  # redrawing at the loop rate would cost more than the tick


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "run",
        help="run the preload controller on a rig at a fixed rate",
        description="Run the control tick (dynamics model, preload strategy, Eq. 22 force "
        "control) against the drivers of a rig TOML. A rig with a [simulation] table starts "
        "simulated peers on this machine. Any driver fault, stale sensor or infeasible tick "
        "ends in the safe state: legs held, preload ramped to its safe value, drives "
        "disabled. Every tick goes to a CSV log.",
        epilog=example_epilog(
            "stewart-apc run --config rigs/sim.toml --duration 30",
            "stewart-apc run --config rigs/sim.toml --duration 5 --rate 1000 --json",
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--config", default="rigs/sim.toml", help="rig TOML (default rigs/sim.toml)")
    p.add_argument("--duration", type=float, default=30.0, help="run length, s (default 30)")
    p.add_argument("--rate", type=float, help="loop rate, Hz (overrides the rig's rate_hz)")
    p.add_argument("--log", help="tick log CSV (default runs/run-<time>.csv)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON, no display")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    if not args.duration > 0:
        raise InputError("--duration", args.duration, "must be positive (s)")
    rig = load_rig(args.config)
    if args.rate is not None:
        if not 1.0 <= args.rate <= 1000.0:
            raise InputError("--rate", args.rate, "must lie in [1, 1000] Hz")
        rig = type(rig)(**{**rig.__dict__, "rate_hz": float(args.rate)})
    log = Path(args.log or f"runs/run-{time.strftime('%Y%m%d-%H%M%S')}.csv")
    simulated = SimulatedRig(simulation_spec(rig)) if rig.simulation is not None else None
    try:
        ports = simulated.ports if simulated else None
        if args.json:
            summary = run(rig, args.duration, log, ports)
        else:
            summary = _run_with_display(rig, args.duration, log, ports)
    except StartupFault as fault:
        print(f"stewart-apc run: error: {fault} (drives left disabled)", file=sys.stderr)
        return 1
    finally:
        if simulated is not None:
            simulated.close()
    data = summary.as_json()
    if args.json:
        print_json(data)
    else:
        _print_summary(data)
    return 0 if summary.final_state.state == "completed" else 1


def _run_with_display(rig, duration, log, ports):
    console = Console(stderr=True)
    shown = {"next": 0.0}
    with Live(_panel(None, rig.rate_hz), console=console, refresh_per_second=DISPLAY_HZ) as live:

        def update(view: TickView) -> None:
            if view.t >= shown["next"]:
                shown["next"] = view.t + 1.0 / DISPLAY_HZ
                live.update(_panel(view, rig.rate_hz))

        return run(rig, duration, log, ports, on_tick=update)


def _panel(view: TickView | None, rate: float) -> Table:
    table = Table(title=f"stewart-apc run at {rate:g} Hz", show_header=True)
    for column in (
        "t (s)",
        "margin (N)",
        "preload (N)",
        "command (N)",
        "start late (us)",
        "status",
    ):
        table.add_column(column, justify="right")
    if view is not None:
        table.add_row(
            f"{view.t:.2f}",
            f"{view.margin:.1f}",
            f"{view.preload:.1f}",
            f"{view.preload_command:.1f}",
            f"{view.late_us:.0f}",
            view.status,
        )
    return table


def _print_summary(data: dict) -> None:
    console = Console()
    final = data["final_state"]
    console.print(
        f"{data['ticks']} ticks at {data['rate_hz']:g} Hz, {data['overruns']} overruns, "
        f"start-time jitter p99 {data['jitter_us_p99']:.0f} us, min margin "
        f"{data['min_margin']} N"
    )
    for fault in data["faults"]:
        console.print(f"fault at tick {fault['tick']}: {fault['kind']}: {fault['message']}")
    console.print(
        f"final state: {final['state']} ({final['reason']}); preload ramped: "
        f"{final['preload_ramped']}; drives: {final['drives']}; log: {data['log']}"
    )
