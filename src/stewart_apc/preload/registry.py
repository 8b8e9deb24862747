"""Preload strategies by name: the ``stewart_apc.strategies`` entry-point group.

Any distribution that declares an entry point in the group appears in
:func:`available_strategies`, first-party or not; names are resolved by the one plugin
loader (:mod:`stewart_apc.plugins`), with its policy for a name several distributions claim.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from stewart_apc.errors import InputError
from stewart_apc.plugins import (
    distribution_name,
    load_entry_point,
    load_plugin,
    plugin_entry_points,
    plugin_names,
)
from stewart_apc.preload.problem import Strategy

ENTRY_POINT_GROUP = "stewart_apc.strategies"


@dataclass(frozen=True)
class StrategyInfo:
    """One installed strategy: entry-point name, summary line and providing distribution."""

    name: str
    summary: str
    distribution: str
    target: str


def available_strategies() -> list[str]:
    """Names of the installed strategies (entry points in ``stewart_apc.strategies``)."""
    return plugin_names(ENTRY_POINT_GROUP)


def describe_strategies() -> list[StrategyInfo]:
    """Every installed strategy with its summary and the distribution that provides it; a
    name several distributions declare is listed once for each."""
    out = []
    for name, points in plugin_entry_points(ENTRY_POINT_GROUP).items():
        for point in points:
            cls: type[Strategy] = load_entry_point(point, "strategy", Strategy)
            out.append(StrategyInfo(name, cls.summary, distribution_name(point), point.value))
    return out


def load_strategy(name: str, **options: Any) -> Strategy:
    """An instance of the installed strategy ``name`` built with ``options``."""
    cls: type[Strategy] = load_plugin(ENTRY_POINT_GROUP, name, "strategy", Strategy)
    try:
        return cls(**options)
    except TypeError as exc:
        raise InputError("strategy_option", options, f"{name}: {exc}") from None
