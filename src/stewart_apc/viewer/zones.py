"""Where each leg force sits relative to the backlash-free region of Eq. 1 and the safe zone
of Eq. 18, and the colour the view gives each zone."""

from __future__ import annotations

import enum

import numpy as np
from numpy.typing import NDArray

from stewart_apc.arrays import FloatArray
from stewart_apc.model.description import ActuatorLimits


class Zone(enum.Enum):
    """``safe``: ``f_bt + f_sm <= sigma f <= f_max - f_sm`` (Eq. 18); ``danger``: inside the
    backlash-free region of Eq. 1 but within the margin ``f_sm`` of one of its ends;
    ``outside``: ``sigma f < f_bt`` (backlash, or the wrong sign) or ``sigma f > f_max``."""

    SAFE = "safe"
    DANGER = "danger"
    OUTSIDE = "outside"


# RGB in [0, 1]: saturated enough that a screenshot tells them apart by pixel counts
ZONE_COLOURS = {
    Zone.SAFE: (0.10, 0.75, 0.20),
    Zone.DANGER: (1.00, 0.65, 0.00),
    Zone.OUTSIDE: (0.90, 0.08, 0.08),
}


def force_sign(forces: FloatArray) -> float:
    """The sign pattern ``sigma`` of Eq. 17 that a set of leg forces follows: the sign of
    their sum (the first tick's, for a log, as the task keeps one sign throughout)."""
    return 1.0 if float(np.sum(forces)) >= 0.0 else -1.0


def leg_zones(forces: FloatArray, limits: ActuatorLimits, sign: float) -> NDArray[np.object_]:
    """The :class:`Zone` of every leg force in ``forces`` (any shape), for the sign pattern
    ``sign`` (+1 all in compression, -1 all in tension); the bounds belong to the inner zone."""
    f = sign * np.asarray(forces, dtype=float)
    lo, hi, margin = limits.threshold, limits.max_force, limits.margin
    inside = (f >= lo) & (f <= hi)
    safe = (f >= lo + margin) & (f <= hi - margin)
    zones: NDArray[np.object_] = np.full(f.shape, Zone.OUTSIDE, dtype=object)
    zones[inside] = Zone.DANGER
    zones[safe] = Zone.SAFE
    return zones
