r"""Minimising over the allowed preloads when they are not convex.

With both signs allowed, :math:`r_{min} \le |f_{r,j}| \le r_{max}` leaves a gap around zero:
the allowed set is :math:`2^m` sign boxes (:func:`~stewart_apc.preload.safe_zone.redundant_boxes`),
not their hull. A convex program is solved on the hull first; only when its optimum falls
in the gap is it solved again on every sign box, keeping the best. The programs work in the
scaled preload :math:`x = f_r / f_{max}`.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from stewart_apc.arrays import FloatArray
from stewart_apc.preload.problem import PreloadProblem
from stewart_apc.preload.safe_zone import inside_redundant_range, redundant_boxes

# Scaled units: 1e-9 of max_force is micro-newtons, far below any force of interest.
GAP_TOL = 1e-9

BoxSolver = Callable[[FloatArray, FloatArray], tuple[FloatArray | None, float]]
"""``(lower, upper) -> (x, value)``: a program's optimum over one box of scaled preloads and
its objective value, ``(None, inf)`` when the box holds no safe preload."""


def minimise_over_sign_boxes(
    problem: PreloadProblem,
    window: bool,
    hull: tuple[FloatArray, FloatArray],
    solve: BoxSolver,
) -> tuple[FloatArray | None, float]:
    """``solve`` on ``hull`` (newtons, from :func:`~stewart_apc.preload.safe_zone.redundant_hull`);
    when its optimum lies outside the redundant range, the best of ``solve`` on each sign
    box (cut to the step window when ``window``)."""
    scale = problem.limits.max_force
    x, value = solve(hull[0] / scale, hull[1] / scale)
    if x is not None and not inside_redundant_range(x * scale, problem, GAP_TOL * scale):
        tried = [solve(lb / scale, ub / scale) for lb, ub in redundant_boxes(problem, window)]
        x, value = min(tried, key=lambda r: r[1], default=(None, math.inf))
    return x, value
