"""Drivers by name: the ``stewart_apc.drivers`` entry-point group.

A rig TOML names each driver; the runtime turns that table into a driver with
``load_driver(table["driver"], table)``. First-party and third-party drivers register the
same way, so installing a distribution is all it takes to add one.
"""

from collections.abc import Mapping
from importlib.metadata import EntryPoint, entry_points
from typing import Any

from stewart_apc.drivers.base import Driver
from stewart_apc.errors import InputError

GROUP = "stewart_apc.drivers"


def available_drivers() -> tuple[str, ...]:
    """Names of the installed drivers, sorted."""
    return tuple(sorted(point.name for point in _entry_points()))


def load_driver(name: str, config: Mapping[str, Any]) -> Driver:
    """Build the driver registered as ``name`` with its configuration table.

    The driver is returned unconfigured; its constructor validates ``config`` and raises
    :class:`InputError` naming the bad field.
    """
    points = {point.name: point for point in _entry_points()}
    if name not in points:
        installed = ", ".join(sorted(points)) or "none"
        raise InputError("driver", name, f"unknown driver; installed: {installed}")
    factory = points[name].load()
    if not (isinstance(factory, type) and issubclass(factory, Driver)):
        raise InputError("driver", name, f"entry point {points[name].value} is not a Driver")
    return factory(config)


def _entry_points() -> list[EntryPoint]:
    return list(entry_points(group=GROUP))
