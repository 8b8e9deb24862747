"""Plugins by entry point: the one loader of every group (strategies, drivers, rig simulators).

A plugin is a name in an entry-point group, pointing at an object (``module:attr``). One
policy for every group: the same name declared twice with the same target (a distribution
seen twice on the path) counts once; declared with different targets, by several
distributions, it is listed with each and refused when loaded, with an :class:`InputError`
naming the distributions, since neither can be said to win. Listing imports no plugin, and
this module imports only the standard library and :mod:`stewart_apc.errors`, so the CLI can
list what is installed without importing a solver.

Reading a group means reading the metadata of every installed distribution (some 6 ms for
two hundred), and a strategy or model is looked up each time one is built, so the groups
are read once per state of the import path: the entries of ``sys.path`` with the
modification time of each, which changes when a distribution is installed into or removed
from one (the same test :mod:`importlib.metadata` applies to its own directory listings).
"""

from __future__ import annotations

import functools
import os
import sys
from importlib.metadata import EntryPoint, entry_points
from typing import Any

from stewart_apc.errors import InputError, missing_module

# A few states of the path are live at once (a test that prepends a folder, then drops it).
_PATH_STATES_KEPT = 16

PathState = tuple[tuple[str, int | None], ...]


def plugin_entry_points(group: str) -> dict[str, tuple[EntryPoint, ...]]:
    """Every name declared in ``group``, sorted, with its entry points: one per distinct
    target, so more than one means several distributions claim the name."""
    return dict(_declared(group, _path_state()))


def _path_state() -> PathState:
    """Each ``sys.path`` entry (the empty one is the working folder) with its modification
    time, ``None`` for one that is not a folder or file on disk."""
    state: list[tuple[str, int | None]] = []
    for entry in sys.path:
        where = os.path.abspath(entry or ".") if isinstance(entry, str) else str(entry)
        try:
            state.append((where, os.stat(where).st_mtime_ns))
        except (OSError, ValueError):
            state.append((where, None))
    return tuple(state)


@functools.lru_cache(maxsize=_PATH_STATES_KEPT)
def _declared(group: str, path_state: PathState) -> tuple[tuple[str, tuple[EntryPoint, ...]], ...]:
    """:func:`plugin_entry_points` read from the metadata, for one ``path_state``."""
    found: dict[str, list[EntryPoint]] = {}
    for point in entry_points(group=group):
        same_name = found.setdefault(point.name, [])
        if all(other.value != point.value for other in same_name):
            same_name.append(point)
    return tuple((name, tuple(found[name])) for name in sorted(found))


def plugin_names(group: str) -> list[str]:
    """The names declared in ``group``, sorted."""
    return list(plugin_entry_points(group))


def distribution_name(point: EntryPoint) -> str:
    """The name of the distribution that declares ``point`` (``?`` when unknown)."""
    dist = point.dist
    return dist.metadata["Name"] if dist is not None else "?"


def load_plugin(group: str, name: str, field: str, base: type[Any] | None = None) -> Any:
    """The object registered as ``name`` in ``group`` (a subclass of ``base`` when given).

    :class:`InputError` names ``field`` and ``name``: an unknown name lists the installed
    ones, a name several distributions declare lists them.
    """
    found = plugin_entry_points(group)
    if name not in found:
        kind = field.rsplit(".", 1)[-1]
        installed = ", ".join(found) or "none"
        raise InputError(field, name, f"unknown {kind}; installed: {installed}")
    points = found[name]
    if len(points) > 1:
        raise InputError(
            field,
            name,
            "provided by several distributions: "
            + ", ".join(f"{distribution_name(p)} ({p.value})" for p in points),
        )
    return load_entry_point(points[0], field, base)


def load_entry_point(point: EntryPoint, field: str, base: type[Any] | None = None) -> Any:
    """The object ``point`` names; with ``base``, :class:`InputError` unless it is a
    subclass of it. A module it needs that is not installed is an :class:`InputError`
    naming the extra that installs it."""
    try:
        target = point.load()
    except ModuleNotFoundError as error:  # an optional dependency: the extra to install
        raise missing_module(error, field, point.name) from None
    if base is not None and not (isinstance(target, type) and issubclass(target, base)):
        raise InputError(
            field, point.name, f"entry point {point.value} is not a {base.__name__} subclass"
        )
    return target
