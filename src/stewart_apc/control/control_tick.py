"""One control tick, as data: measurement in, ``(a, B)``, strategy, force command out.

The same code runs in the simulation and on the rig (docs/architecture.md, "One control tick"):

1. the dynamics model turns the desired state and the *measured* wrench into the affine
   leg-force model ``f = a + B f_r`` (Eq. 15);
2. the strategy picks the preload (Eqs. 16-18) from last tick's, under the sign pattern the
   first tick fixed (Eq. 1 holds one sign for the whole task): :func:`solve_preload`;
3. Eq. 22 turns the preload error into the ballscrew position ``x_bd``, and a position loop
   turns that into the velocity the EPOS2's velocity mode takes.

A strategy that plans over the ticks to come (:meth:`Strategy.preview_length`) gets a
preview when the caller passes the trajectory ahead (:class:`~.forecast.Upcoming`): the
dynamics model on those desired states and the forecast wrench (:class:`~.forecast.WrenchForecast`).

Optionally (all off by default) the set-point is conditioned so the loop can follow it
(docs/loop-analysis.md): a Butterworth low-pass on the measured wrench before the dynamics
model (:class:`WrenchLowPass`), and a deadband and a rate limit on the strategy's preload
that never leave the safe zone of Eq. 18 (:func:`condition_preload`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from stewart_apc.arrays import FloatArray
from stewart_apc.control.force_control import ForceController
from stewart_apc.control.forecast import Upcoming, WrenchForecast
from stewart_apc.control.redundant_leg import RedundantLegParams
from stewart_apc.errors import InputError
from stewart_apc.model.description import ActuatorLimits
from stewart_apc.preload.problem import (
    PreloadPreview,
    PreloadProblem,
    PreloadSolution,
    Status,
    Strategy,
)
from stewart_apc.preload.safe_zone import inside_redundant_range, safe_margin

if TYPE_CHECKING:  # the models' package loads Pinocchio; a tick only calls one it is given
    from stewart_apc.dynamics.model import DynamicsModel


@dataclass(frozen=True, slots=True)
class Measurement:
    """What the drivers read at the start of a tick: ``wrench`` (6,) on the platform at
    the interaction point in O, ``preload`` (m,) the redundant legs' forces (N, compression
    positive), ``ballscrew`` the redundant ballscrew's position (m) in the force loop's
    frame (spring compression plus the leg's length change)."""

    time: float
    wrench: FloatArray
    preload: FloatArray
    ballscrew: float


@dataclass(frozen=True, slots=True)
class Desired:
    """The trajectory at this tick: pose, twist, acceleration (6,) each, and the redundant
    leg's desired length change ``x_sd`` (m) from the start."""

    pose: FloatArray
    twist: FloatArray
    accel: FloatArray
    redundant_change: float


@dataclass(frozen=True, slots=True)
class TickOutput:
    """``solution`` the strategy's preload; ``measured_forces`` legs 1-6 under the measured
    preload (``a + B f_r,measured``) and ``measured_margin`` their distance to the safe zone
    (Eq. 18); ``ballscrew_target`` Eq. 22's ``x_bd`` (m); ``velocity`` the redundant leg's
    velocity command (m/s)."""

    solution: PreloadSolution
    measured_forces: FloatArray
    measured_margin: float
    ballscrew_target: float
    velocity: float


def task_sign(forces: FloatArray) -> float:
    """The sign Eq. 1 holds the legs to for the whole task, from the first tick's leg
    ``forces``: ``1.0`` (compression) if they sum to zero or more, else ``-1.0`` (tension)."""
    return 1.0 if forces.sum() >= 0 else -1.0


def solve_preload(
    strategy: Strategy,
    a: FloatArray,
    B: FloatArray,
    limits: ActuatorLimits,
    previous: FloatArray | None,
    sign: str,
    preview: PreloadPreview | None = None,
) -> tuple[PreloadSolution, PreloadProblem, str]:
    """One optimiser step: the solution, its problem and the sign pattern from now on.
    ``preview`` forecasts the ticks that follow, for a strategy that plans over them."""
    problem = PreloadProblem(a, B, limits, previous, sign, preview=preview)
    solution = strategy.solve(problem)
    if sign == "auto":
        # Eq. 1 fixes each leg's sign for the whole task: the first tick chooses it.
        sign = "compression" if task_sign(solution.leg_forces) > 0 else "tension"
    return solution, problem, sign


def prescribed_preload(
    a: FloatArray,
    B: FloatArray,
    limits: ActuatorLimits,
    previous: FloatArray | None,
    sign: str,
    preload: float,
) -> tuple[PreloadSolution, PreloadProblem, str]:
    """:func:`solve_preload` for a preload set by the caller instead of a strategy: the
    solution holds it with its leg forces, ``safe`` when every leg is in the safe zone of
    Eq. 18 and the preload in the redundant range, else ``danger`` (never ``optimal``: no
    cost was minimised)."""
    started = time.perf_counter()
    problem = PreloadProblem(a, B, limits, previous, sign)
    value = np.array([preload])
    forces = problem.leg_forces(value)
    safe = safe_margin(forces.tolist(), problem) >= 0.0 and inside_redundant_range(
        value, problem, 0.0
    )
    solution = problem.solution(
        value, Status.SAFE if safe else Status.DANGER, "prescribed", started
    )
    if sign == "auto":
        sign = "compression" if task_sign(forces) > 0 else "tension"
    return solution, problem, sign


def ballscrew_velocity(
    target: float, previous_target: float, position: float, gain: float, tick: float, limit: float
) -> float:
    """Position loop for a velocity-mode drive: feed-forward of the target's rate plus
    ``gain`` (1/s) times the position error, clamped to ``+-limit`` (m/s)."""
    velocity = (target - previous_target) / tick + gain * (target - position)
    return min(max(velocity, -limit), limit)


def butterworth_low_pass(order: int, cutoff: float) -> tuple[list[float], list[float]]:
    """Numerator and denominator of the digital Butterworth low-pass of ``order`` 1 or 2
    whose -3 dB point is at ``cutoff`` times the sampling rate: the analogue prototype
    ``1 / (s + 1)`` or ``1 / (s^2 + sqrt(2) s + 1)`` at the prewarped cutoff
    ``K = tan(pi cutoff)``, mapped by the bilinear transform; unit gain at DC."""
    k = math.tan(math.pi * cutoff)
    if order == 1:
        gain = k / (1.0 + k)
        return [gain, gain], [1.0, (k - 1.0) / (k + 1.0)]
    norm = 1.0 / (1.0 + math.sqrt(2.0) * k + k * k)
    gain = k * k * norm
    return (
        [gain, 2.0 * gain, gain],
        [1.0, 2.0 * (k * k - 1.0) * norm, (1.0 - math.sqrt(2.0) * k + k * k) * norm],
    )


def steady_state(b: list[float], a: list[float]) -> list[float]:
    """The transposed direct form II state of a unit-DC-gain filter that has seen a unit
    input for ever (``scipy.signal.lfilter_zi``'s): state ``i`` holds
    ``sum_{j > i} (b_j - a_j)``, since input and output are both 1."""
    terms = [bj - aj for bj, aj in zip(b, a, strict=True)]
    return [sum(terms[i + 1 :]) for i in range(len(terms) - 1)]


class WrenchLowPass:
    """Butterworth low-pass of ``order`` 1 or 2 with a ``cutoff_hz`` -3 dB point, on each
    wrench component at the tick rate.

    Designed by the bilinear transform with the cutoff prewarped (``scipy.signal.butter``'s
    design, written out for the two orders: :func:`butterworth_low_pass`), run in
    transposed direct form II. The first sample starts it at steady state, so the first
    tick sees the wrench as measured instead of a step from zero. At DC it delays the
    wrench by ``1 / (2 pi f_c)`` (order 1) or ``sqrt(2) / (2 pi f_c)`` (order 2); for
    uniform noise of a ``+-n`` band it leaves about ``n sqrt(f_c / f_Nyquist)``.
    """

    __slots__ = ("a", "b", "state")

    def __init__(self, cutoff_hz: float, tick: float, order: int = 2):
        nyquist = 0.5 / tick
        if order not in (1, 2) or isinstance(order, bool):
            raise InputError("wrench_filter_order", order, "must be 1 or 2")
        if not (
            isinstance(cutoff_hz, int | float)
            and math.isfinite(cutoff_hz)
            and 0.0 < cutoff_hz < nyquist
        ):
            raise InputError(
                "wrench_cutoff_hz",
                cutoff_hz,
                f"must lie in (0, {nyquist:g}) Hz (the tick's Nyquist)",
            )
        self.b, self.a = butterworth_low_pass(order, cutoff_hz * tick)
        self.state: list[FloatArray] | None = None

    def __call__(self, wrench: FloatArray) -> FloatArray:
        """One sample in, one filtered sample out."""
        b, a = self.b, self.a
        if self.state is None:
            self.state = [z * wrench for z in steady_state(b, a)]
        state = self.state
        out = b[0] * wrench + state[0]
        last = len(state) - 1
        for i in range(last):
            state[i] = b[i + 1] * wrench - a[i + 1] * out + state[i + 1]
        state[last] = b[last + 1] * wrench - a[last + 1] * out
        return out


def condition_preload(
    solution: PreloadSolution,
    problem: PreloadProblem,
    previous: FloatArray,
    deadband: float | None = None,
    max_step: float | None = None,
) -> PreloadSolution:
    """The strategy's ``solution`` held and slowed so that the loop can follow it, never
    outside the safe zone.

    ``deadband`` (N): the preload stays at ``previous`` while the optimum is within
    ``deadband`` of it, and otherwise trails the optimum by ``deadband`` (a play operator),
    so noise on the optimum smaller than the band does not reach the set-point;
    ``max_step`` (N per tick): the preload moves at most this far from ``previous``.
    Whatever results is kept only if every leg is in the safe zone of Eq. 18 (and the
    preload in the redundant actuator's range); otherwise the preload moves on from it
    towards the optimum just far enough to be safe. When the optimum itself is not safe
    (danger, infeasible), the strategy's solution is returned as it is.
    """
    optimum = solution.preload
    target = optimum
    if deadband is not None:
        target = np.clip(previous, optimum - deadband, optimum + deadband)
    if max_step is not None:
        target = previous + np.clip(target - previous, -max_step, max_step)
    if not solution.found or np.array_equal(target, optimum):
        return solution
    if not inside_redundant_range(target, problem, 0.0):
        return solution
    t = _first_safe(problem, problem.leg_forces(target), problem.leg_forces(optimum))
    if t >= 1.0:
        return solution
    preload = target + t * (optimum - target)
    return problem.solution(
        preload,
        Status.SAFE,
        solution.strategy,
        time.perf_counter() - solution.solve_time_s,
        {**solution.extras, "optimum": optimum},
    )


def _first_safe(problem: PreloadProblem, start: FloatArray, end: FloatArray) -> float:
    """The smallest ``t`` in [0, 1] with every leg of ``start + t (end - start)`` in the safe
    zone; ``end`` is safe, and the safe set along the segment is an interval."""
    lo, hi = problem.safe_bounds
    best = 1.0
    for sigma in problem.patterns:
        f0, df = sigma * start, sigma * (end - start)
        # lo <= f0 + t df <= hi, leg by leg: lower bounds on t where the leg moves towards
        # the inside, upper bounds where it moves out.
        with np.errstate(divide="ignore", invalid="ignore"):
            to_lo, to_hi = (lo - f0) / df, (hi - f0) / df
        rising, falling = df > 0.0, df < 0.0
        first = max(0.0, *to_lo[rising], *to_hi[falling])
        last = min(1.0, *to_hi[rising], *to_lo[falling])
        still = df == 0.0
        if np.all((f0[still] >= lo) & (f0[still] <= hi)) and first <= last:
            best = min(best, first)
    return best


class ControlTick:
    """The tick with what it carries between calls: the previous preload, the sign
    pattern, Eq. 22's state and the last ballscrew target.

    Set-point conditioning, each off unless given (docs/loop-analysis.md):
    ``wrench_cutoff_hz`` a Butterworth low-pass of ``wrench_filter_order`` (1 or 2) on the
    measured wrench before the dynamics model (:class:`WrenchLowPass`);
    ``preload_deadband`` (N) and ``preload_rate_limit`` (N/s) on the strategy's preload
    (:func:`condition_preload`), which never leave the safe zone. ``forecast`` forecasts
    the wrench of the ticks a planning strategy previews; without it no preview is built.
    """

    def __init__(
        self,
        model: DynamicsModel,
        strategy: Strategy,
        limits: ActuatorLimits,
        params: RedundantLegParams,
        tick: float,
        position_gain: float,
        max_velocity: float,
        *,
        wrench_cutoff_hz: float | None = None,
        wrench_filter_order: int = 2,
        preload_rate_limit: float | None = None,
        preload_deadband: float | None = None,
        forecast: WrenchForecast | None = None,
    ):
        for name, value in (
            ("preload_rate_limit", preload_rate_limit),
            ("preload_deadband", preload_deadband),
        ):
            if value is not None and not (
                isinstance(value, int | float) and math.isfinite(value) and value > 0.0
            ):
                raise InputError(name, value, "must be a positive finite number or None")
        self.model = model
        self.strategy = strategy
        self.limits = limits
        self.force = ForceController(params, tick)
        self.stiffness = params.stiffness_estimate
        self.tick = tick
        self.position_gain = position_gain
        self.max_velocity = max_velocity
        self.wrench_filter = (
            None
            if wrench_cutoff_hz is None
            else WrenchLowPass(wrench_cutoff_hz, tick, wrench_filter_order)
        )
        self.deadband = preload_deadband
        self.forecast = forecast
        self.max_step = None if preload_rate_limit is None else preload_rate_limit * tick
        self.previous: FloatArray | None = None
        self.sign = "auto"
        self.target = 0.0

    def start(self, measured_preload: float, redundant_change: float) -> None:
        """Begin at rest: the force loop holds the spring compression the preload shows."""
        self.force.reset(measured_preload / self.stiffness)
        self.target = self.force.delta + redundant_change

    def __call__(
        self,
        desired: Desired,
        measurement: Measurement,
        upcoming: Upcoming | None = None,
        preload: float | None = None,
    ) -> TickOutput:
        """One tick; ``upcoming``, the trajectory after it, previews the ticks to come
        (with the wrench from :attr:`forecast`) for a strategy that plans over them.
        ``preload`` (N) prescribes the redundant leg's set-point instead of the strategy
        (:func:`prescribed_preload`: the tune's excitation); everything else runs as ever."""
        wrench = measurement.wrench
        if self.wrench_filter is not None:
            wrench = self.wrench_filter(wrench)
        affine = self.model.affine(
            desired.pose[None], desired.twist[None], desired.accel[None], wrench[None]
        )
        a, B = affine.a[0], affine.B[0]
        previous = self.previous
        if preload is not None:
            solution, problem, self.sign = prescribed_preload(
                a, B, self.limits, previous, self.sign, preload
            )
        else:
            preview = None
            if upcoming is not None and self.forecast is not None:
                wrenches = self.forecast(upcoming.tick, wrench)
                ahead = self.model.affine(upcoming.pose, upcoming.twist, upcoming.accel, wrenches)
                preview = PreloadPreview(ahead.a, ahead.B)
            solution, problem, self.sign = solve_preload(
                self.strategy, a, B, self.limits, previous, self.sign, preview
            )
            if previous is not None and (self.deadband is not None or self.max_step is not None):
                solution = condition_preload(
                    solution, problem, previous, self.deadband, self.max_step
                )
        self.previous = solution.preload
        measured = a + B @ measurement.preload
        f_7d = float(solution.preload[0])
        return TickOutput(
            solution=solution,
            measured_forces=measured,
            measured_margin=safe_margin(measured.tolist(), problem),
            ballscrew_target=self.target,
            velocity=self.command(f_7d, float(measurement.preload[0]), desired, measurement),
        )

    def command(
        self, f_7d: float, f_7m: float, desired: Desired, measurement: Measurement
    ) -> float:
        """Eq. 22 and the position loop: the redundant leg's velocity command (m/s)."""
        previous, self.target = self.target, self.force.update(f_7d, f_7m, desired.redundant_change)
        return ballscrew_velocity(
            self.target,
            previous,
            measurement.ballscrew,
            self.position_gain,
            self.tick,
            self.max_velocity,
        )
