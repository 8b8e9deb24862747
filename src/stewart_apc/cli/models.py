"""``stewart-apc models``: how far the static and paper models are from the exact one."""

from __future__ import annotations

import argparse
from dataclasses import asdict

from stewart_apc.cli import example_epilog
from stewart_apc.cli.common import (
    Subparsers,
    add_platform_argument,
    console,
    platform_from_args,
    print_json,
)
from stewart_apc.errors import InputError
from stewart_apc.model.trajectories import OPTIMISATION_CASES

# 3 mm at 100 Hz is 120 g: beyond it the load cases describe no machine
HIGHEST_FREQUENCY = 100.0


def register(sub: Subparsers) -> None:
    p = sub.add_parser(
        "models",
        help="compare the dynamics models (static, paper) with the exact rigid multibody",
        description="Runs each Section 4.2 load case at the given frequencies (the paper's is "
        "0.1 Hz) and prints the largest and RMS difference of each model's leg forces from "
        "the exact closed-chain model (no external wrench, zero preload).",
        epilog=example_epilog(
            "stewart-apc models --platform paper-upper",
            "stewart-apc models --frequencies 0.1,2,5 --json",
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_platform_argument(p)
    p.add_argument(
        "--frequencies",
        default="0.1,1,5",
        help=f"load-case frequencies in Hz, up to {HIGHEST_FREQUENCY:g} (default 0.1,1,5)",
    )
    p.add_argument("--json", action="store_true", help="print the rows as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from rich.table import Table

    from stewart_apc.dynamics.differences import model_differences

    platform = platform_from_args(args)
    try:
        freqs = [float(f) for f in args.frequencies.split(",")]
    except ValueError:
        raise InputError("--frequencies", args.frequencies, "expected numbers in Hz") from None
    if any(not 0 < f <= HIGHEST_FREQUENCY for f in freqs):
        raise InputError(
            "--frequencies", args.frequencies, f"each must lie in (0, {HIGHEST_FREQUENCY:g}] Hz"
        )
    rows = [
        model_differences(platform, case.scaled(case.frequency / f))
        for f in freqs
        for case in OPTIMISATION_CASES.values()
    ]
    if args.json:
        print_json({"platform": platform.name, "rows": [asdict(r) for r in rows]})
        return 0
    t = Table(title=f"leg-force difference from the rigid model, {platform.name} (N)")
    for h in ("case", "Hz", "static max", "static rms", "paper max", "paper rms"):
        t.add_column(h, justify="right")
    for r in rows:
        t.add_row(
            r.case,
            f"{r.frequency_hz:g}",
            f"{r.max_N['static']:.2f}",
            f"{r.rms_N['static']:.2f}",
            f"{r.max_N['paper']:.2f}",
            f"{r.rms_N['paper']:.2f}",
        )
    console().print(t)
    return 0
