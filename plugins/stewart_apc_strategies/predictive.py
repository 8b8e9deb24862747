r"""Eq. 16 planned over the previewed ticks, with the redundant leg's force loop in the model.

The myopic strategies pick each tick's preload for that tick's :math:`(a, B)` and leave the
force loop's lag to the safety margin :math:`f_{sm}`. When the trajectory is prescribed, the
problem carries a preview of the ticks to come
(:class:`~stewart_apc.preload.problem.PreloadPreview`) and this strategy plans the
commanded preloads :math:`u_0 \dots u_{N-1}` so that the preloads the leg will actually
*reach*, predicted by a linear model of its force loop,

.. math:: s_{j+1} = A_\ell s_j + b_\ell u_j, \qquad y_j = c_\ell s_{j+1}
          \quad\Longrightarrow\quad y = \Phi s_0 + \Gamma u,

keep the legs in the safe zone (Eq. 18) at every tick of the horizon. The model is a
first-order lag :math:`y_{j+1} = \alpha y_j + (1 - \alpha) u_j`,
:math:`\alpha = e^{-T/\tau}`, or any discrete loop model with unit DC gain, such as the
linearised loop of :func:`~stewart_apc.control.force_control.closed_loop_matrices`. Its state
:math:`s_0` is carried from tick to tick by the commands actually issued (the problem's
``previous``); before the first tick the leg is taken at rest at the first command.

In the scaled preload :math:`x = u / f_{max}`, per sign pattern :math:`\sigma` (Eq. 17):

.. math::

    \min_{x, t \ge 0} \; \sum_j \|a_j + B_j y_j\|^2 + \|y_j\|^2
        + w \sum_j \|x_j - x_{j-1}\|^2 + \rho \sum_j t_j

subject to :math:`\ell - t_j \le \sigma (a_j + B_j y_j) \le u + t_j` (the predicted
measured forces, softened by :math:`t_j` so that a forecast the leg cannot meet still gives
the best attainable plan), the current tick's own safe zone
:math:`\ell \le \sigma (a_0 + B_0 x_0) \le u` as a hard constraint (the command is never
unsafe for the load it is issued under), every :math:`x_j` in the redundant range and, with
the step limit on, :math:`|x_j - x_{j-1}| \le \Delta_{max}` along the whole horizon. The cost
is Eq. 16 summed over the horizon on the reached preloads plus the smoothness term
:math:`w`. The redundant range's sign gap is handled as in the ``qp`` strategy: the hull
first, then each sign box (one sign for the whole horizon) when the plan falls in the gap.

Without a preview, or when the current tick has no safe command, the tick is the myopic
problem and is solved by the ``qp`` strategy (Eqs. 16-18 on this tick alone, least
violation when no preload is safe). The sparsity pattern of each program shape is built once
and its values overwritten each tick.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import replace
from typing import NamedTuple

import numpy as np
import qpsolvers
import scipy.sparse as sp

from stewart_apc.arrays import BoolArray, FloatArray
from stewart_apc.errors import InputError
from stewart_apc.preload.problem import PreloadProblem, PreloadSolution, Status, Strategy
from stewart_apc.preload.safe_zone import inside_redundant_range, redundant_boxes, redundant_hull
from stewart_apc.preload.sign_boxes import GAP_TOL
from stewart_apc_strategies.qp import QpStrategy

# N: a predicted shortfall below a millinewton counts as none.
_SLACK_TOL = 1e-3


class PredictiveStrategy(Strategy):
    """Eq. 16 over a previewed horizon with a force-loop model, as one QP per tick."""

    name = "predictive"
    summary = "plans Eq. 16 over the previewed ticks with the force loop's lag modelled (QP)"

    def __init__(
        self,
        time_constant: float = 0.1,
        tick: float = 0.01,
        horizon: int | None = None,
        loop: tuple[FloatArray, FloatArray, FloatArray] | None = None,
        smoothing: float = 0.1,
        penalty: float = 1e4,
        solver: str = "clarabel",
    ):
        for field, value in (("time_constant", time_constant), ("tick", tick)):
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise InputError(field, value, "must be a positive finite time (s)")
        for field, value in (("smoothing", smoothing), ("penalty", penalty)):
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise InputError(field, value, "must be a finite number >= 0")
        if horizon is None:
            horizon = max(2, round(3.0 * time_constant / tick))
        if isinstance(horizon, bool) or not isinstance(horizon, int) or horizon < 1:
            raise InputError("horizon", horizon, "must be a whole number of ticks >= 1")
        self.myopic = QpStrategy(solver=solver)
        self.solver = solver
        self.horizon = horizon
        self.smoothing = float(smoothing)
        self.penalty = float(penalty)
        self._A, self._b, self._c = _loop_model(loop, float(time_constant), float(tick))
        self._Phi, self._Gamma, self._rest = _prediction(self._A, self._b, self._c, horizon)
        self._state: FloatArray | None = None
        self._patterns: dict[tuple[int, ...], tuple[_Pattern, _Pattern]] = {}

    def preview_length(self) -> int:
        return self.horizon - 1

    def solve(self, problem: PreloadProblem) -> PreloadSolution:
        started = time.perf_counter()
        state = self._start_state(problem)
        preview = problem.preview
        plan = None
        if preview is not None and len(preview) > 0 and self.horizon > 1:
            plan = self._plan(problem, state)
        if plan is None:
            solution = self.myopic.solve(problem)
            x = solution.preload
            solution = replace(solution, strategy=self.name)
        else:
            x, shortfall = plan
            status = Status.OPTIMAL if shortfall <= _SLACK_TOL else Status.SAFE
            extras = {"predicted_shortfall_N": shortfall}
            solution = problem.solution(x, status, self.name, started, extras)
        self._state = state if problem.previous is not None else np.outer(x, self._rest)
        return solution

    def _start_state(self, problem: PreloadProblem) -> FloatArray | None:
        """The loop's state at this tick, one row per redundant leg, advanced from the last
        tick's by the command it issued; ``None`` before the first tick."""
        previous = problem.previous
        if previous is None:
            return None
        if self._state is None or self._state.shape[0] != problem.m:
            # A problem out of sequence: the leg taken at rest at the last command.
            return np.outer(previous, self._rest)
        advanced: FloatArray = self._state @ self._A.T + np.outer(previous, self._b)
        return advanced

    def _plan(
        self, problem: PreloadProblem, state: FloatArray | None
    ) -> tuple[FloatArray, float] | None:
        """The first command of the best plan over the allowed patterns and its predicted
        shortfall (N); ``None`` when the current tick has no safe command."""
        preview = problem.preview
        assert preview is not None
        scale = problem.limits.max_force
        m, n = problem.m, min(self.horizon, len(preview) + 1)
        a = np.vstack([problem.a[None, :], preview.a[: n - 1]]) / scale
        B = np.concatenate([problem.B[None], preview.B[: n - 1]])
        # Reached preloads y = F + G x, per leg; before the first tick s_0 = rest * x_0.
        gamma = self._Gamma[:n, :n].copy()
        if state is None:
            free = np.zeros((n, m))
            gamma[:, 0] += self._Phi[:n] @ self._rest
        else:
            free = (self._Phi[:n] @ state.T) / scale
        # Commands held over blocks (move blocking): x = T v, v one command per block.
        T = np.kron(_blocking(n), np.eye(m))
        G = np.kron(gamma, np.eye(m)) @ T
        F = free.ravel()
        # Forces f = f0 + M v over the horizon: (n * 6,) and (n * 6, blocks * m).
        M = np.einsum("jil,jlc->jic", B, G.reshape(n, m, -1)).reshape(6 * n, -1)
        f0 = (a + np.einsum("jil,jl->ji", B, free)).ravel()
        D = (np.eye(n * m) - np.eye(n * m, k=-m)) @ T
        d = np.zeros(n * m)
        d[:m] = problem.start / scale
        w = self.smoothing
        H = M.T @ M + G.T @ G + w * D.T @ D
        q = M.T @ f0 + G.T @ F - w * D.T @ d
        best: tuple[FloatArray, float] | None = None
        best_cost = math.inf
        for sigma in problem.patterns:
            program = _Program(problem, sigma, n, T.shape[1] // m, a[0], B[0], f0, M, H, q)
            z, cost = self._on_boxes(program)
            if z is not None and cost < best_cost:
                shortfall = float(z[program.k * m :].max()) * scale
                best, best_cost = (z[:m] * scale, shortfall), cost
        return best

    def _on_boxes(self, program: _Program) -> tuple[FloatArray | None, float]:
        """The best plan over the sign boxes: one sign of the redundant preload for the whole
        horizon. While the leg holds a sign the plan keeps it, and the other boxes are tried
        only when that one has no safe command; before the first tick, the hull first and the
        sign boxes when its plan falls in the gap, as the ``qp`` strategy does."""
        problem = program.problem
        scale = problem.limits.max_force
        boxes = redundant_boxes(problem, False)
        if problem.previous is not None:
            held = [b for b in boxes if np.all((b[0] <= problem.start) & (problem.start <= b[1]))]
            if held:
                z, cost = self._on_box(program, held[0])
                if z is not None:
                    return z, cost
        else:
            hull = redundant_hull(problem, False)
            assert hull is not None
            z, cost = self._on_box(program, hull)
            nx = program.k * problem.m
            if z is None or inside_redundant_range(z[:nx] * scale, problem, GAP_TOL * scale):
                return z, cost
        tried = [self._on_box(program, box) for box in boxes]
        return min(tried, key=lambda r: r[1], default=(None, math.inf))

    def _on_box(
        self, program: _Program, box: tuple[FloatArray, FloatArray]
    ) -> tuple[FloatArray | None, float]:
        """The horizon QP with every command in ``box`` (newtons): its solution ``z = (x, t)``
        and cost, ``(None, inf)`` when the current tick has no safe command in it."""
        problem, n, k = program.problem, program.n, program.k
        scale = problem.limits.max_force
        m = problem.m
        nx = k * m
        lb, ub = box[0] / scale, box[1] / scale
        lower, upper = np.tile(lb, k), np.tile(ub, k)
        window = problem.uses_step_limit(self.step_limit_default)
        step = problem.limits.step / scale
        if window:
            start = problem.start / scale
            lower[:m] = np.maximum(lb, start - step)
            upper[:m] = np.minimum(ub, start + step)
            if np.any(lower[:m] > upper[:m]):
                return None, math.inf
        rate = window and k > 1
        lo, hi = (v / scale for v in problem.safe_bounds)
        # The horizon's upper rows only when some box point could reach f_max - f_sm.
        reach = np.abs(program.M) @ np.maximum(np.abs(lower), np.abs(upper))
        upper_rows = bool(np.any(program.sigma * program.f0 + reach > hi))
        G, h = _constraints(
            program.sigma * program.B0,
            program.sigma * program.M,
            program.sigma * program.a0 - lo,
            hi - program.sigma * program.a0,
            program.sigma * program.f0 - lo,
            hi - program.sigma * program.f0,
            lower,
            upper,
            step if rate else None,
            upper_rows,
            n,
            k,
            m,
        )
        P = np.zeros((nx + k, nx + k))
        P[:nx, :nx] = 2.0 * program.H
        c = np.concatenate([2.0 * program.q, np.full(k, self.penalty)])
        z = self._run(P, c, G, h, (n, k, m, int(rate), int(upper_rows)))
        if z is None:
            return None, math.inf
        x = z[:nx]
        return z, float(x @ program.H @ x + 2.0 * program.q @ x + self.penalty * z[nx:].sum())

    def _run(
        self, P: FloatArray, c: FloatArray, G: FloatArray, h: FloatArray, key: tuple[int, ...]
    ) -> FloatArray | None:
        """Solve through the backend; the sparse patterns of ``P`` and ``G`` of a program shape
        are built once (every entry the layout can fill) and refilled each tick."""
        cached = self._patterns.get(key)
        if cached is None:
            n, k, m, rate, upper_rows = key
            one = np.ones(1)
            blocked = np.tril(np.ones((n, n))) @ _blocking(n)
            structure, _ = _constraints(
                np.ones((6, m)),
                np.kron(blocked, np.ones((6, m))).astype(float),
                np.ones(6),
                np.ones(6),
                np.ones(6 * n),
                np.ones(6 * n),
                np.tile(one, k * m),
                np.tile(one, k * m),
                1.0 if rate else None,
                bool(upper_rows),
                n,
                k,
                m,
            )
            dense_P = np.zeros(P.shape)
            dense_P[: k * m, : k * m] = 1.0
            cached = self._patterns[key] = (_Pattern.of(dense_P != 0), _Pattern.of(structure != 0))
        P_pattern, G_pattern = cached
        with warnings.catch_warnings():
            # Backends warn on infeasible problems; infeasibility is an expected answer here.
            warnings.simplefilter("ignore")
            solution = qpsolvers.solve_problem(
                qpsolvers.Problem(P_pattern.filled(P), c, G_pattern.filled(G), h),
                solver=self.solver,
            )
        return np.asarray(solution.x, dtype=float) if solution.found else None


class _Program(NamedTuple):
    """One tick's horizon QP under one sign pattern, before the box: ``n`` ticks, ``k``
    blocks, forces ``f0 + M v`` over the horizon, cost ``v H v + 2 q v``, the current tick's
    ``a0``, ``B0``."""

    problem: PreloadProblem
    sigma: float
    n: int
    k: int
    a0: FloatArray
    B0: FloatArray
    f0: FloatArray
    M: FloatArray
    H: FloatArray
    q: FloatArray


class _Pattern(NamedTuple):
    """A sparse matrix whose structure is fixed and whose values are refilled in place."""

    matrix: sp.csc_matrix
    mask: BoolArray

    @classmethod
    def of(cls, mask: BoolArray) -> _Pattern:
        matrix = sp.csc_matrix(mask.astype(float))
        # csc stores column by column, rows ascending: the order of mask.T's True entries.
        return cls(matrix, mask.T.copy())

    def filled(self, dense: FloatArray) -> sp.csc_matrix:
        self.matrix.data[:] = dense.T[self.mask]
        return self.matrix


def _constraints(
    B0: FloatArray,
    M: FloatArray,
    low0: FloatArray,
    high0: FloatArray,
    low: FloatArray,
    high: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    step: float | None,
    upper_rows: bool,
    n: int,
    k: int,
    m: int,
) -> tuple[FloatArray, FloatArray]:
    """``G z <= h`` on ``z = (x, t)``, signs folded in: the current tick's safe zone
    ``-B0 x_0 <= low0``, ``B0 x_0 <= high0``; the horizon's ``-M x - t <= low`` and, with
    ``upper_rows``, ``M x - t <= high`` (one ``t_b`` per block's ticks); ``t >= 0``; the
    box; and the rate ``|v_j - v_{j-1}| <= step`` between blocks when ``step`` is given
    (``n`` ticks, ``k`` blocks of ``m`` commands)."""
    nx = k * m
    rates = (k - 1) * m if step is not None else 0
    soft = 12 * n if upper_rows else 6 * n
    G = np.zeros((12 + soft + k + 2 * nx + 2 * rates, nx + k))
    h = np.empty(len(G))
    G[:6, :m], h[:6] = -B0, low0
    G[6:12, :m], h[6:12] = B0, high0
    per_tick = np.kron(_blocking(n), np.ones((6, 1)))
    r = 12
    G[r : r + 6 * n, :nx], G[r : r + 6 * n, nx:], h[r : r + 6 * n] = -M, -per_tick, low
    r += 6 * n
    if upper_rows:
        G[r : r + 6 * n, :nx], G[r : r + 6 * n, nx:], h[r : r + 6 * n] = M, -per_tick, high
        r += 6 * n
    G[r : r + k, nx:], h[r : r + k] = -np.eye(k), 0.0
    r += k
    G[r : r + nx, :nx], h[r : r + nx] = np.eye(nx), upper
    r += nx
    G[r : r + nx, :nx], h[r : r + nx] = -np.eye(nx), -lower
    r += nx
    if step is not None:
        D = (np.eye(nx) - np.eye(nx, k=-m))[m:]
        G[r : r + rates, :nx], h[r : r + rates] = D, step
        G[r + rates :, :nx], h[r + rates :] = -D, step
    return G, h


def _blocking(n: int) -> FloatArray:
    """``T`` (n, k): which block holds each tick's command. Blocks of 1, 1, 2, 2, 4, 4, ...
    ticks: the near commands free, the far ones (which the loop smooths anyway) held."""
    lengths: list[int] = []
    size = 1
    while sum(lengths) < n:
        lengths += [size, size]
        size *= 2
    T = np.zeros((n, len(lengths)))
    j = 0
    for b, length in enumerate(lengths):
        T[j : j + length, b] = 1.0
        j += length
        if j >= n:
            return T[:, : b + 1]
    return T


def _loop_model(
    loop: tuple[FloatArray, FloatArray, FloatArray] | None, time_constant: float, tick: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(A, b, c)`` of the force loop: ``loop`` checked, or the first-order lag."""
    if loop is None:
        alpha = math.exp(-tick / time_constant)
        return np.array([[alpha]]), np.array([1.0 - alpha]), np.array([1.0])
    try:
        A, b, c = (np.array(v, dtype=float) for v in loop)
    except (TypeError, ValueError):
        raise InputError("loop", loop, "must be (A, b, c) arrays") from None
    n = len(b)
    if A.shape != (n, n) or b.shape != (n,) or c.shape != (n,) or not np.isfinite(A).all():
        raise InputError(
            "loop", f"A {A.shape}, b {b.shape}, c {c.shape}", "expected (n, n), (n,), (n,)"
        )
    if np.max(np.abs(np.linalg.eigvals(A))) >= 1.0:
        raise InputError("loop", "A", "the loop model must be stable (poles inside |z| = 1)")
    gain = float(c @ np.linalg.solve(np.eye(n) - A, b))
    if abs(gain - 1.0) > 1e-6:
        raise InputError("loop", gain, "the loop model's DC gain must be 1 (it tracks the preload)")
    return A, b, c


def _prediction(
    A: FloatArray, b: FloatArray, c: FloatArray, horizon: int
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``Phi`` (N, n), ``Gamma`` (N, N) of ``y = Phi s_0 + Gamma u`` (``y_j = c s_{j+1}``) and
    the rest state per unit preload ``r = (I - A)^{-1} b``."""
    n = len(b)
    Phi = np.empty((horizon, n))
    markov = np.empty(horizon)
    row = c.copy()
    for j in range(horizon):
        markov[j] = row @ b
        row = row @ A
        Phi[j] = row
    Gamma = np.zeros((horizon, horizon))
    for j in range(horizon):
        Gamma[j, : j + 1] = markov[j::-1]
    rest = np.asarray(np.linalg.solve(np.eye(n) - A, b), dtype=np.float64)
    return Phi, Gamma, rest
