"""``stewart-apc strategies``: the installed preload strategies (entry points).

Listing them imports none of them: a strategy module pulls in its solver (numba, HiGHS,
qpsolvers), and the list needs only each class's ``summary``, read from the module's
source when it is a literal there. A strategy whose summary is not (inherited, computed)
is loaded and asked, through :func:`stewart_apc.preload.registry.describe_strategies`. The
entry points are read by the one plugin loader (:mod:`stewart_apc.plugins`), which imports
no plugin and no SciPy.
"""

from __future__ import annotations

import argparse
import ast
import importlib.util
from dataclasses import dataclass
from importlib.metadata import EntryPoint

from stewart_apc.cli import example_epilog
from stewart_apc.cli.common import Subparsers, console, print_json
from stewart_apc.plugins import distribution_name, plugin_entry_points

# stewart_apc.preload.registry.ENTRY_POINT_GROUP, which imports SciPy; a test checks they agree
GROUP = "stewart_apc.strategies"


@dataclass(frozen=True)
class Listed:
    """One installed strategy as the list shows it."""

    name: str
    summary: str
    distribution: str
    target: str


def register(sub: Subparsers) -> None:
    p = sub.add_parser(
        "strategies",
        help="list the installed preload strategies",
        description=f"Every preload strategy registered in the '{GROUP}' entry-point "
        "group, first-party or installed by another distribution.",
        epilog=example_epilog("stewart-apc strategies", "stewart-apc strategies --json"),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    found = installed_strategies()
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
    from rich.table import Table

    t = Table(title=f"Preload strategies ({GROUP})")
    for col in ("name", "summary", "distribution"):
        t.add_column(col)
    for s in found:
        t.add_row(s.name, s.summary, s.distribution)
    console().print(t)
    return 0


def installed_strategies() -> list[Listed]:
    """What :func:`stewart_apc.preload.registry.describe_strategies` returns, in the same
    order, without importing a strategy whose summary its source states."""
    out = []
    for name, points in plugin_entry_points(GROUP).items():
        for ep in points:
            summary = literal_summary(ep)
            if summary is None:
                return _described()
            out.append(Listed(name, summary, distribution_name(ep), ep.value))
    return out


def literal_summary(ep: EntryPoint) -> str | None:
    """The string literal assigned to ``summary`` in the body of the class the entry point
    names, or None when the source does not state one."""
    module, _, attr = ep.value.partition(":")
    if not attr or "." in attr:
        return None
    try:
        spec = importlib.util.find_spec(module.strip())
    except (ImportError, ValueError):
        return None
    if spec is None or not spec.origin or not spec.origin.endswith(".py"):
        return None
    try:
        with open(spec.origin, "rb") as fh:
            tree = ast.parse(fh.read(), spec.origin)
    except (OSError, SyntaxError, ValueError):
        return None
    for node in tree.body:
        if isinstance(node, ast.ClassDef) and node.name == attr.strip():
            for item in node.body:
                target: ast.expr
                value: ast.expr | None
                if isinstance(item, ast.Assign) and len(item.targets) == 1:
                    target, value = item.targets[0], item.value
                elif isinstance(item, ast.AnnAssign):
                    target, value = item.target, item.value
                else:
                    continue
                if (
                    isinstance(target, ast.Name)
                    and target.id == "summary"
                    and isinstance(value, ast.Constant)
                    and isinstance(value.value, str)
                ):
                    return value.value
    return None


def _described() -> list[Listed]:
    from stewart_apc.preload.registry import describe_strategies

    return [Listed(s.name, s.summary, s.distribution, s.target) for s in describe_strategies()]
