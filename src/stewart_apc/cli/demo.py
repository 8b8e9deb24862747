"""``stewart-apc demo``: the paper's results on the built-in platforms, in under a minute."""

from __future__ import annotations

import argparse
from pathlib import Path

from rich.console import Console

from stewart_apc.cli import example_epilog
from stewart_apc.cli.efficiency import table3
from stewart_apc.description import load_platform
from stewart_apc.efficiency import AXES, full_range_sweep
from stewart_apc.plots import plot_efficiency


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "demo",
        help="reproduce the paper's results on the built-in platforms",
        description="Prints Table 3 for both presets and writes Fig. 9 (both variants) as PNG "
        "into the output folder.",
        epilog=example_epilog("stewart-apc demo --out out"),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--out", default="out", help="folder for the figures (default: out)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    console = Console()
    out = Path(args.out)
    platforms = [load_platform(name) for name in ("paper-upper", "paper-inner")]
    for platform in platforms:
        console.print(table3(platform.name, [full_range_sweep(platform, a) for a in AXES]))
    fig9 = plot_efficiency([full_range_sweep(p, "tx") for p in platforms], out / "fig9.png")
    console.print(f"Fig. 9 (x translation, upper and inner variants): {fig9}")
    return 0
