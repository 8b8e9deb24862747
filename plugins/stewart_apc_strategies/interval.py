r"""The exact optimum of Eqs. 16-18 for one redundant leg, in closed form.

With :math:`m = 1`, :math:`f_i = a_i + b_i x`. Under the sign pattern :math:`\sigma` the safe
zone of leg i (Eq. 18), :math:`\ell \le \sigma (a_i + b_i x) \le u` with
:math:`\ell = f_{bt} + f_{sm}`, :math:`u = f_{max} - f_{sm}`, is an interval of :math:`x`
(a half-line pair; all of :math:`\mathbb{R}` or nothing when :math:`b_i = 0`). Intersecting
the six legs and the redundant range gives the safe set as at most four intervals. The cost
of Eq. 16 is a convex quadratic in :math:`x`,

.. math:: L^2(x) = \|a + b x\|^2 + x^2, \qquad
          x^\star = \arg\min L^2 = -\frac{a \cdot b}{b \cdot b + 1},

so the optimum over an interval is :math:`x^\star` clamped to it, and the best interval is the
one whose clamp lies nearest :math:`x^\star`.

When the safe set is empty, the preload of least violation minimises the convex
piecewise-linear :math:`V(x) = \max_i \max(\ell - \sigma f_i, \sigma f_i - u)`, also in closed
form (see :func:`least_violation`).
"""

from __future__ import annotations

import math
import time
from operator import mul

import numpy as np

from stewart_apc.errors import InputError
from stewart_apc.preload import (
    PreloadProblem,
    PreloadSolution,
    Status,
    Strategy,
    safe_margin,
)

Interval = tuple[float, float, float]
"""``(low, high, sigma)``: preloads in ``[low, high]`` keep every leg safe under ``sigma``."""


class IntervalStrategy(Strategy):
    """Exact Eqs. 16-18 for m = 1 by interval intersection and a clamped 1-D minimiser."""

    name = "interval"
    summary = "exact optimum of Eqs. 16-18 for one redundant leg, closed form (microseconds)"

    def solve(self, problem: PreloadProblem) -> PreloadSolution:
        started = time.perf_counter()
        a, b = scalar_model(problem)
        x_star = -sum(map(mul, a, b)) / (sum(map(mul, b, b)) + 1.0)
        intervals = safe_intervals(a, b, problem)
        window = step_window(problem, default=False)
        if window is not None:
            reachable = [
                (max(lo, window[0]), min(hi, window[1]), s)
                for lo, hi, s in intervals
                if lo <= window[1] and hi >= window[0]
            ]
        else:
            reachable = intervals
        if reachable:
            x = nearest_point(reachable, x_star)
            status = Status.OPTIMAL
        elif intervals:
            p = float(problem.start[0])
            x = p + _clamp(nearest_point(intervals, p) - p, problem.limits.step)
            status = Status.DANGER
        else:
            x = least_violation(a, b, problem, window, x_star)
            status = Status.INFEASIBLE
        return fast_solution(problem, a, b, x, status, self.name, started)


def scalar_model(problem: PreloadProblem) -> tuple[list[float], list[float]]:
    """``(a, b)`` as Python floats: scalar arithmetic on six numbers beats numpy calls."""
    if problem.m != 1:
        raise InputError(
            "B",
            f"shape {problem.B.shape}",
            "this strategy handles one redundant leg (m = 1); use qp or lp for m > 1",
        )
    return problem.a.tolist(), problem.B.ravel().tolist()


def safe_intervals(a: list[float], b: list[float], problem: PreloadProblem) -> list[Interval]:
    """The safe set of Eqs. 17-18 within the redundant range, as disjoint intervals."""
    lo, hi = problem.safe_bounds
    out = []
    for sigma in problem.patterns:
        # sigma f_i in [lo, hi] is f_i in [f_lo, f_hi]; a plain loop beats numpy on six legs.
        f_lo, f_hi = (lo, hi) if sigma > 0.0 else (-hi, -lo)
        left, right = -math.inf, math.inf
        for ai, bi in zip(a, b, strict=True):
            if bi > 0.0:
                l, r = (f_lo - ai) / bi, (f_hi - ai) / bi
            elif bi < 0.0:
                l, r = (f_hi - ai) / bi, (f_lo - ai) / bi
            elif f_lo <= ai <= f_hi:
                continue
            else:
                left, right = math.inf, -math.inf
                break
            if l > left:
                left = l
            if r < right:
                right = r
        for rl, rr in problem.redundant_ranges:
            l = left if left > rl else rl
            r = right if right < rr else rr
            if l <= r:
                out.append((l, r, sigma))
    return out


def step_window(problem: PreloadProblem, default: bool) -> tuple[float, float] | None:
    """``[p - dmax, p + dmax]`` around the previous preload when the step limit is on."""
    if not problem.uses_step_limit(default):
        return None
    p = float(problem.start[0])
    return p - problem.limits.step, p + problem.limits.step


def nearest_point(intervals: list[Interval], x: float) -> float:
    """The point of the union of ``intervals`` nearest ``x``."""
    best, gap = x, math.inf
    for lo, hi, _ in intervals:
        y = lo if x < lo else hi if x > hi else x
        if abs(y - x) < gap:
            best, gap = y, abs(y - x)
    return best


def least_violation(
    a: list[float],
    b: list[float],
    problem: PreloadProblem,
    window: tuple[float, float] | None,
    fallback: float,
) -> float:
    r"""The preload of least maximum violation of Eq. 18 over the redundant range (and the
    step window, when it meets the range).

    Per pattern, :math:`V` is the maximum of lines :math:`s_k x + c_k`, two per leg with
    opposite slopes. Its minimum over :math:`\mathbb{R}` is the highest crossing of a rising
    line with a falling one (any such pair bounds :math:`V` from below and, by LP duality, two
    lines suffice), attained where that pair crosses; over an interval, clamp to it since
    :math:`V` is convex. Without rising (falling) lines :math:`V` is monotone and the lower
    (upper) end is best; with neither it is flat and ``fallback`` is clamped instead.
    """
    lo, hi = problem.safe_bounds
    boxes = list(problem.redundant_ranges)
    if window is not None:
        inside = [
            (max(l, window[0]), min(r, window[1]))
            for l, r in boxes
            if l <= window[1] and r >= window[0]
        ]
        boxes = inside or boxes
    best_x, best_v = fallback, math.inf
    for sigma in problem.patterns:
        lines = []
        for ai, bi in zip(a, b, strict=True):
            lines.append((-sigma * bi, lo - sigma * ai))
            lines.append((sigma * bi, sigma * ai - hi))
        rising = [ln for ln in lines if ln[0] > 0.0]
        falling = [ln for ln in lines if ln[0] < 0.0]
        height, x0 = -math.inf, fallback
        for sp, cp in rising:
            for sq, cq in falling:
                x = (cq - cp) / (sp - sq)
                y = sp * x + cp
                if y > height:
                    height, x0 = y, x
        for l, r in boxes:
            if rising and not falling:
                x = l
            elif falling and not rising:
                x = r
            else:
                x = min(max(x0, l), r)
            v = max(s * x + c for s, c in lines)
            if v < best_v:
                best_x, best_v = x, v
    return best_x


def fast_solution(
    problem: PreloadProblem,
    a: list[float],
    b: list[float],
    x: float,
    status: Status,
    strategy: str,
    started: float,
) -> PreloadSolution:
    """:meth:`PreloadProblem.solution` for m = 1 in scalar arithmetic (the hot path)."""
    forces = [ai + bi * x for ai, bi in zip(a, b, strict=True)]
    margin = safe_margin(forces, problem)
    violation = 0.0
    if status is Status.INFEASIBLE:
        outside = min(max(l - x, x - r, 0.0) for l, r in problem.redundant_ranges)
        violation = max(-margin, outside)
    return PreloadSolution(
        preload=np.array([x]),
        leg_forces=np.array(forces),
        status=status,
        margin=margin,
        cost=math.hypot(*forces, x),
        solve_time_s=time.perf_counter() - started,
        violation_N=violation,
        strategy=strategy,
    )


def _clamp(x: float, bound: float) -> float:
    return -bound if x < -bound else bound if x > bound else x
