"""The dynamics models: each answers ``affine(pose, twist, accel, wrench) -> AffineForces``.

``static`` (Eq. 15), ``paper`` (Eqs. 2-14) and ``rigid`` (the exact multibody through
Pinocchio) implement one interface, :class:`DynamicsModel`, so a strategy or a simulation
can swap them by name.
"""

from __future__ import annotations

from collections.abc import Callable

from stewart_apc.dynamics.model import DynamicsModel
from stewart_apc.dynamics.paper import PaperModel
from stewart_apc.dynamics.rigid import RigidModel
from stewart_apc.dynamics.static import StaticModel
from stewart_apc.errors import InputError
from stewart_apc.model.description import Platform

__all__ = ["MODELS", "DynamicsModel", "PaperModel", "RigidModel", "StaticModel", "make_model"]

MODELS: dict[str, Callable[[Platform], DynamicsModel]] = {
    "static": StaticModel,
    "paper": PaperModel,
    "rigid": RigidModel,
}


def make_model(name: str, platform: Platform) -> DynamicsModel:
    """The dynamics model called ``name`` for ``platform``."""
    if name not in MODELS:
        raise InputError("model", name, f"unknown dynamics model; models: {', '.join(MODELS)}")
    return MODELS[name](platform)
