"""What the rig knows of the ticks to come, for a strategy that plans over them.

On the rig the trajectory is prescribed (the rig file's load case, or a hold) but the
specimen is not modelled, so the forecast of the affine model ``f = a_j + B_j f_r`` of the
next ticks (:class:`~stewart_apc.preload.problem.PreloadPreview`) takes the desired states
from the trajectory (:class:`Upcoming`) and the wrench from what has been measured
(:class:`WrenchForecast`): one cycle earlier in a repeated test, else the current one held.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stewart_apc.arrays import FloatArray
from stewart_apc.errors import InputError


@dataclass(frozen=True, slots=True)
class Upcoming:
    """The prescribed trajectory over the ticks after tick ``tick``, nearest first: pose,
    twist and acceleration, (H, 6) each."""

    tick: int
    pose: FloatArray
    twist: FloatArray
    accel: FloatArray


class WrenchForecast:
    r"""The measured wrench of the next ``length`` ticks, forecast from the last cycle.

    In a test that repeats every ``period`` ticks, once a whole cycle has been recorded the
    wrench of tick :math:`k + j` is forecast as the one recorded a cycle earlier at the same
    phase, shifted by how far the wrench now differs from a cycle ago:

    .. math:: \hat w_{k+j} = w_{k+j-P} + (w_k - w_{k-P}),

    so the forecast starts at the measurement and follows the shape of the last cycle.
    Ticks past ``end``, where the trajectory holds its last pose, take the forecast of
    ``end``. Before a whole cycle, without a period (``0``: a hold, a single pass), and
    from ``end`` on, the current wrench is held. The buffers are allocated once; each call
    fills and returns the same ``(length, 6)`` array.
    """

    __slots__ = ("cycle", "end", "first", "out", "period", "phases", "steps")

    def __init__(self, length: int, period: int, end: int):
        for name, value, low in (("length", length, 1), ("period", period, 0), ("end", end, 0)):
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise InputError(name, value, f"must be a whole number of ticks >= {low}")
        self.period = period
        self.end = end
        self.cycle = np.zeros((max(period, 1), 6))
        self.first: int | None = None
        self.out = np.empty((length, 6))
        self.steps = np.arange(1, length + 1)
        self.phases = np.empty(length, dtype=np.int64)

    def __call__(self, tick: int, wrench: FloatArray) -> FloatArray:
        """Record ``wrench`` measured at ``tick`` and forecast the ``length`` ticks after."""
        period, out = self.period, self.out
        if self.first is None:
            self.first = tick
        if period == 0:
            out[:] = wrench
            return out
        now = tick % period
        if tick - self.first >= period and tick < self.end:
            phases = self.phases
            np.add(self.steps, tick, out=phases)
            np.minimum(phases, self.end, out=phases)
            np.remainder(phases, period, out=phases)
            np.take(self.cycle, phases, axis=0, out=out)
            out += wrench - self.cycle[now]
        else:
            out[:] = wrench
        self.cycle[now] = wrench
        return out
