r"""The safe zone of Eq. 18 and the redundant actuator's range, as a strategy tests them.

Legs 1-6 are safe when, under one sign pattern :math:`\sigma` of Eq. 17,

.. math:: f_{bt} + f_{sm} \le \sigma f_i \le f_{max} - f_{sm}, \quad i = 1..6, \quad (18)

and each redundant preload lies in :math:`r_{min} \le |f_{r,j}| \le r_{max}` with a sign it
may take: one interval per allowed sign, so the allowed preloads of m legs are ``2^m`` boxes
(one when a single sign is allowed) and their hull is convex only then.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from stewart_apc.arrays import FloatArray
from stewart_apc.model.description import ActuatorLimits

if TYPE_CHECKING:  # the problem evaluates its solutions with these helpers
    from stewart_apc.preload.problem import PreloadProblem


def redundant_ranges(limits: ActuatorLimits) -> tuple[tuple[float, float], ...]:
    """The intervals one redundant preload may take: ``[r_min, r_max]`` for compression,
    ``[-r_max, -r_min]`` for tension, both when ``redundant_sign`` is ``"both"``."""
    lo, hi = limits.redundant_min, limits.redundant_max
    if limits.redundant_sign == "compression":
        return ((lo, hi),)
    if limits.redundant_sign == "tension":
        return ((-hi, -lo),)
    return ((-hi, -lo), (lo, hi))


def safe_margin(forces: list[float], problem: PreloadProblem) -> float:
    r"""The signed distance of the leg forces to the boundary of the safe zone (Eq. 18),

    .. math:: \max_\sigma \min_i \min(\sigma f_i - (f_{bt} + f_{sm}),
              (f_{max} - f_{sm}) - \sigma f_i),

    over the sign patterns the problem allows; only the extreme forces matter.

    :implements: Eq. 18
    """
    lo, hi = problem.safe_bounds
    f_min, f_max = min(forces), max(forces)
    best = -math.inf
    for sigma in problem.patterns:
        if sigma > 0.0:
            worst = min(f_min - lo, hi - f_max)
        else:
            worst = min(-f_max - lo, hi + f_min)
        if worst > best:
            best = worst
    return best


def redundant_violation(preload: FloatArray | list[float], problem: PreloadProblem) -> float:
    """How far (N) a preload lies outside the redundant actuator's allowed range."""
    worst = 0.0
    for x in np.asarray(preload, dtype=float).tolist():
        gap = min(max(lo - x, x - hi, 0.0) for lo, hi in problem.redundant_ranges)
        worst = max(worst, gap)
    return worst


def in_redundant_range(x: float, problem: PreloadProblem, tol: float = 0.0) -> bool:
    """Whether one redundant preload lies in one of the redundant ranges (to ``tol``)."""
    return any(lo - tol <= x <= hi + tol for lo, hi in problem.redundant_ranges)


def inside_redundant_range(preload: FloatArray, problem: PreloadProblem, tol: float) -> bool:
    """Whether every component lies in one of the redundant ranges (to ``tol``)."""
    return all(in_redundant_range(x, problem, tol) for x in np.asarray(preload).tolist())


def safe_zone_rows(
    problem: PreloadProblem, sigma: float, scale: float
) -> tuple[FloatArray, FloatArray]:
    """:func:`batched_safe_zone_rows` of one problem: ``G`` (12, m) and ``h`` (12,)."""
    return batched_safe_zone_rows(problem.a, problem.B, problem.limits, sigma, scale)


def batched_safe_zone_rows(
    a: FloatArray, B: FloatArray, limits: ActuatorLimits, sigma: float, scale: float
) -> tuple[FloatArray, FloatArray]:
    r"""Eq. 18 under pattern ``sigma`` as :math:`G x \le h` (12 rows) in the scaled preload
    :math:`x = f_r / s`: :math:`-\sigma B x \le (\sigma a - \ell)/s` and
    :math:`\sigma B x \le (u - \sigma a)/s`, with :math:`\ell = f_{bt} + f_{sm}` and
    :math:`u = f_{max} - f_{sm}`; ``a`` (..., 6) and ``B`` (..., 6, m), any leading batch
    axes, give ``G`` (..., 12, m) and ``h`` (..., 12)."""
    lo, hi = limits.threshold + limits.margin, limits.max_force - limits.margin
    sB = sigma * B
    sa = sigma * a
    return np.concatenate([-sB, sB], axis=-2), np.concatenate([sa - lo, hi - sa], axis=-1) / scale


def redundant_boxes(problem: PreloadProblem, window: bool) -> list[tuple[FloatArray, FloatArray]]:
    """The allowed preloads as boxes ``(lower, upper)``: one per sign combination of the m
    redundant legs (``2^m`` when they may take both signs), each cut to the step window
    ``|f_r - previous| <= step`` when ``window``; boxes the window misses are dropped."""
    m = problem.m
    boxes = [(np.empty(0), np.empty(0))]
    for _ in range(m):
        boxes = [
            (np.append(lb, lo), np.append(ub, hi))
            for lb, ub in boxes
            for lo, hi in problem.redundant_ranges
        ]
    if window:
        start, step = problem.start, problem.limits.step
        boxes = [(np.maximum(lb, start - step), np.minimum(ub, start + step)) for lb, ub in boxes]
        boxes = [(lb, ub) for lb, ub in boxes if np.all(lb <= ub)]
    return boxes


def redundant_hull(problem: PreloadProblem, window: bool) -> tuple[FloatArray, FloatArray] | None:
    """The smallest box holding every allowed preload (cut to the step window when
    ``window``); ``None`` when the window misses the redundant range."""
    lo = min(r[0] for r in problem.redundant_ranges)
    hi = max(r[1] for r in problem.redundant_ranges)
    lb, ub = np.full(problem.m, lo), np.full(problem.m, hi)
    if window:
        start, step = problem.start, problem.limits.step
        lb, ub = np.maximum(lb, start - step), np.minimum(ub, start + step)
        if np.any(lb > ub):
            return None
    return lb, ub
