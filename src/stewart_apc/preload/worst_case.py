r"""The worst case of a batch of affine models over a workspace and a load envelope: how well
the redundant legs can keep legs 1-6 in the safe zone, and with how much preload.

For every sample k (a pose and a wrench) the legs carry :math:`f = a_k + B_k f_r` (Eq. 15).
Under one sign pattern :math:`\sigma` of Eq. 17, held for the whole task as Eq. 1 asks, and
with each preload bounded, :math:`\ell_r \le f_{r,j} \le u_r` (the hull of the redundant
range of :func:`~stewart_apc.preload.safe_zone.redundant_ranges`, cut to a design bound):

- the **largest margin** :math:`t_k^*` is the safe-zone margin of Eq. 18 that the best
  preload reaches,

  .. math:: t_k^* = \max_{f_r,\,t} t \quad \text{s.t.} \quad
            f_{bt} + f_{sm} + t \le \sigma (a_k + B_k f_r) \le f_{max} - f_{sm} - t;

  :math:`t_k^* \ge 0` exactly when some bounded preload keeps every leg in the safe zone,
  and the worst case of the task is :math:`\min_k t_k^*` (newtons);
- the **least preload** :math:`p_k^*` is the smallest :math:`\max_j |f_{r,j}|` that keeps
  every leg in the safe zone (infinite where :math:`t_k^* < 0`), and the task's peak
  preload is :math:`\max_k p_k^*`.

Both are small linear programs, one per sample; the samples are independent, so one program
holds them all, block by block (the sum of the blocks' objectives is optimal only when each
block is), and HiGHS solves the batch in one call. The preloads are scaled by
:math:`f_{max}` as in :mod:`~stewart_apc.preload.least_violation`. The gap
:math:`|f_{r,j}| < r_{min}` of a redundant leg that takes both signs is not excluded: the
programs run on the hull, which can only understate the least preload below
:math:`r_{min}`, never at the loads that set the peak.

For one redundant leg the measure of Table 3 is the worst **preload ratio**
(:func:`worst_ratio`): the smallest :math:`\sigma r_i` of the ratios
:math:`r_i = B_{i,0}` under the better pattern, negative where the ratios change sign.
"""

from __future__ import annotations

from typing import NamedTuple

import highspy
import numpy as np

from stewart_apc.arrays import FloatArray
from stewart_apc.model.description import ActuatorLimits
from stewart_apc.preload.highs import quiet_highs
from stewart_apc.preload.safe_zone import batched_safe_zone_rows, redundant_ranges

PATTERNS = (1.0, -1.0)


class BatchBounds(NamedTuple):
    """The bounds the programs put on each preload (N), ``lower <= f_r,j <= upper``."""

    lower: float
    upper: float


def preload_bounds(limits: ActuatorLimits, bound: float | None = None) -> BatchBounds:
    """The hull of the redundant range, cut to ``|f_r,j| <= bound`` when a bound is given."""
    ranges = redundant_ranges(limits)
    lo, hi = min(r[0] for r in ranges), max(r[1] for r in ranges)
    if bound is not None:
        lo, hi = max(lo, -bound), min(hi, bound)
    return BatchBounds(lo, hi)


def worst_ratio(B: FloatArray) -> tuple[float, float]:
    r"""Over a batch ``B`` ``(N, 6, 1)``, :math:`\max_\sigma \min_{k, i} \sigma r_{k,i}` and
    the ratio sign :math:`\sigma` that attains it: Table 3's lowest ratio over a whole task
    that keeps one preload sign, negative when the ratios change sign somewhere."""
    r = B[:, :, 0]
    low, high = float(r.min()), float(r.max())
    return (low, 1.0) if low >= -high else (-high, -1.0)


def largest_margins(
    a: FloatArray, B: FloatArray, limits: ActuatorLimits, sigma: float, bounds: BatchBounds
) -> FloatArray:
    """``(N,)``: :math:`t_k^*`, the largest safe-zone margin (N) a bounded preload reaches at
    each sample under pattern ``sigma``."""
    scale = limits.max_force
    n, m = len(a), B.shape[2]
    G, h = batched_safe_zone_rows(a, B, limits, sigma, scale)
    rows = np.concatenate([G, np.ones((n, 12, 1))], axis=2)
    cost = np.append(np.zeros(m), -1.0)
    lower = np.append(np.full(m, bounds.lower / scale), -np.inf)
    upper = np.append(np.full(m, bounds.upper / scale), np.inf)
    z = _solve_blocks(cost, rows, h, lower, upper)
    if z is None:  # the box is never empty and t is free: HiGHS failed
        raise RuntimeError("the largest-margin program did not solve")
    margins: FloatArray = z[:, m] * scale
    return margins


def least_preloads(
    a: FloatArray, B: FloatArray, limits: ActuatorLimits, sigma: float, bounds: BatchBounds
) -> FloatArray:
    r"""``(N,)``: :math:`p_k^*`, the smallest :math:`\max_j |f_{r,j}|` (N) that keeps every
    leg in the safe zone under pattern ``sigma``; infinite where no bounded preload does."""
    scale = limits.max_force
    n, m = len(a), B.shape[2]
    out = np.full(n, np.inf)
    safe = largest_margins(a, B, limits, sigma, bounds) >= 0.0
    if not safe.any():
        return out
    G, h = batched_safe_zone_rows(a[safe], B[safe], limits, sigma, scale)
    k = len(G)
    eye = np.broadcast_to(np.eye(m), (k, m, m))
    ones = np.ones((k, m, 1))
    rows = np.concatenate(
        [
            np.concatenate([G, np.zeros((k, 12, 1))], axis=2),
            np.concatenate([eye, -ones], axis=2),
            np.concatenate([-eye, -ones], axis=2),
        ],
        axis=1,
    )
    rhs = np.concatenate([h, np.zeros((k, 2 * m))], axis=1)
    cost = np.append(np.zeros(m), 1.0)
    lower = np.append(np.full(m, bounds.lower / scale), 0.0)
    upper = np.append(np.full(m, bounds.upper / scale), np.inf)
    z = _solve_blocks(cost, rows, rhs, lower, upper)
    if z is None:  # each block was shown feasible above
        raise RuntimeError("the least-preload program did not solve")
    out[safe] = z[:, m] * scale
    return out


def _solve_blocks(
    cost: FloatArray, rows: FloatArray, rhs: FloatArray, lower: FloatArray, upper: FloatArray
) -> FloatArray | None:
    """``min sum_k cost . z_k`` s.t. ``rows[k] z_k <= rhs[k]``, ``lower <= z_k <= upper``
    for the N independent blocks ``z_k``; ``(N, n)`` or None when infeasible."""
    n_blocks, n_rows, n = rows.shape
    highs = quiet_highs()
    inf = highs.inf
    highs.addCols(
        n_blocks * n,
        np.tile(cost, n_blocks),
        np.tile(np.maximum(lower, -inf), n_blocks),
        np.tile(np.minimum(upper, inf), n_blocks),
        0,
        [],
        [],
        [],
    )
    nz = rows != 0.0
    columns = np.broadcast_to(np.arange(n_blocks)[:, None, None] * n + np.arange(n), rows.shape)
    per_row = nz.reshape(-1, n).sum(axis=1)
    highs.addRows(
        n_blocks * n_rows,
        np.full(n_blocks * n_rows, -inf),
        rhs.reshape(-1),
        int(per_row.sum()),
        np.concatenate([[0], np.cumsum(per_row)[:-1]]).astype(np.int32),
        columns[nz].astype(np.int32),
        rows[nz],
    )
    highs.run()
    if highs.getModelStatus() != highspy.HighsModelStatus.kOptimal:
        return None
    return np.array(highs.getSolution().col_value).reshape(n_blocks, n)
