"""Arguments every subcommand shares: the platform, vectors typed as ``a,b,c``, JSON out."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

import numpy as np
from rich.console import Console

from stewart_apc.description import Platform, available_presets, load_platform
from stewart_apc.errors import InputError


def add_platform_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--platform",
        default="paper-upper",
        help=f"a preset ({', '.join(available_presets())}) or a path to a platform .toml or "
        "generated .urdf (default: paper-upper)",
    )


def platform_from_args(args: argparse.Namespace) -> Platform:
    return load_platform(args.platform)


def parse_vector(text: str, length: int, field: str) -> np.ndarray:
    """``"1,2,3"`` to a finite float array of ``length``; errors name ``field``."""
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise InputError(field, text, f"expected {length} comma-separated numbers") from None
    if len(values) != length:
        raise InputError(field, text, f"expected {length} comma-separated numbers")
    if not all(math.isfinite(v) for v in values):
        raise InputError(field, text, "must be finite (found NaN or inf)")
    return np.array(values)


def print_json(data: Any) -> None:
    json.dump(data, sys.stdout, indent=None, separators=(", ", ": "))
    sys.stdout.write("\n")


def parse_options(pairs: list[str], field: str = "--strategy-option") -> dict[str, Any]:
    """``["solver=osqp", "weight=0.1"]`` to ``{"solver": "osqp", "weight": 0.1}``."""
    options: dict[str, Any] = {}
    for pair in pairs:
        key, sep, text = pair.partition("=")
        if not sep or not key:
            raise InputError(field, pair, "expected KEY=VALUE")
        options[key.strip()] = _scalar(text.strip())
    return options


def _scalar(text: str) -> Any:
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def console() -> Console:
    """Rich console on stdout; wide enough for tables when piped to a file."""
    return Console(width=None if sys.stdout.isatty() else 160)
