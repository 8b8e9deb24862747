"""The dynamics models: each answers ``affine(pose, twist, accel, wrench) -> AffineForces``.

``static`` (Eq. 15), ``paper`` (Eqs. 2-14) and ``rigid`` (the exact multibody through
Pinocchio) implement one interface, :class:`stewart_apc.dynamics.model.DynamicsModel`, so a
strategy or a simulation can swap them by name. :func:`make_model` imports only the model
it builds (``rigid`` pulls in Pinocchio, ``static`` a compiled kernel).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from stewart_apc.errors import InputError

if TYPE_CHECKING:
    from stewart_apc.dynamics.model import DynamicsModel
    from stewart_apc.model.description import Platform

# name -> (module, class)
MODELS: dict[str, tuple[str, str]] = {
    "static": ("stewart_apc.dynamics.static", "StaticModel"),
    "paper": ("stewart_apc.dynamics.paper", "PaperModel"),
    "rigid": ("stewart_apc.dynamics.rigid", "RigidModel"),
}


def make_model(name: str, platform: Platform) -> DynamicsModel:
    """The dynamics model called ``name`` for ``platform``."""
    if name not in MODELS:
        raise InputError("model", name, f"unknown dynamics model; models: {', '.join(MODELS)}")
    module, cls = MODELS[name]
    model: DynamicsModel = getattr(importlib.import_module(module), cls)(platform)
    return model
