"""``stewart-apc strategies``: the installed preload strategies (entry points)."""

from __future__ import annotations

import argparse

from rich.console import Console
from rich.table import Table

from stewart_apc.cli import example_epilog
from stewart_apc.cli.common import print_json
from stewart_apc.preload import ENTRY_POINT_GROUP, describe_strategies


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "strategies",
        help="list the installed preload strategies",
        description=f"Every preload strategy registered in the '{ENTRY_POINT_GROUP}' entry-point "
        "group, first-party or installed by another distribution.",
        epilog=example_epilog("stewart-apc strategies", "stewart-apc strategies --json"),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    found = describe_strategies()
    if args.json:
        print_json(
            [
                {
                    "name": s.name,
                    "summary": s.summary,
                    "distribution": s.distribution,
                    "target": s.target,
                }
                for s in found
            ]
        )
        return 0
    t = Table(title=f"Preload strategies ({ENTRY_POINT_GROUP})")
    for col in ("name", "summary", "distribution"):
        t.add_column(col)
    for s in found:
        t.add_row(s.name, s.summary, s.distribution)
    Console().print(t)
    return 0
