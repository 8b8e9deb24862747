"""One control tick, as data: measurement in, ``(a, B)``, strategy, force command out.

The same code runs in the simulation and on the rig (DESIGN.md, "one control tick"):

1. the dynamics model turns the desired state and the *measured* wrench into the affine
   leg-force model ``f = a + B f_r`` (Eq. 15);
2. the strategy picks the preload (Eqs. 16-18) from last tick's, under the sign pattern the
   first tick fixed (Eq. 1 holds one sign for the whole task): :func:`solve_preload`;
3. Eq. 22 turns the preload error into the ballscrew position ``x_bd``, and a position loop
   turns that into the velocity the EPOS2's velocity mode takes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stewart_apc.description import ActuatorLimits
from stewart_apc.force_control import ForceController
from stewart_apc.preload import PreloadProblem, PreloadSolution, Strategy, safe_margin
from stewart_apc.redundant_leg import RedundantLegParams


@dataclass(frozen=True, slots=True)
class Measurement:
    """What the drivers read at the start of a tick: ``wrench`` (6,) on the platform at
    the interaction point in O, ``preload`` (m,) the redundant legs' forces (N, compression
    positive), ``ballscrew`` the redundant ballscrew's position (m) in the force loop's
    frame (spring compression plus the leg's length change)."""

    time: float
    wrench: np.ndarray
    preload: np.ndarray
    ballscrew: float


@dataclass(frozen=True, slots=True)
class Desired:
    """The trajectory at this tick: pose, twist, acceleration (6,) each, and the redundant
    leg's desired length change ``x_sd`` (m) from the start."""

    pose: np.ndarray
    twist: np.ndarray
    accel: np.ndarray
    redundant_change: float


@dataclass(frozen=True, slots=True)
class TickOutput:
    """``solution`` the strategy's preload; ``measured_forces`` legs 1-6 under the measured
    preload (``a + B f_r,measured``) and ``measured_margin`` their distance to the safe zone
    (Eq. 18); ``ballscrew_target`` Eq. 22's ``x_bd`` (m); ``velocity`` the redundant leg's
    velocity command (m/s)."""

    solution: PreloadSolution
    measured_forces: np.ndarray
    measured_margin: float
    ballscrew_target: float
    velocity: float


def task_sign(forces: np.ndarray) -> float:
    """The sign Eq. 1 holds the legs to for the whole task, from the first tick's leg
    ``forces``: ``1.0`` (compression) if they sum to zero or more, else ``-1.0`` (tension)."""
    return 1.0 if forces.sum() >= 0 else -1.0


def solve_preload(
    strategy: Strategy,
    a: np.ndarray,
    B: np.ndarray,
    limits: ActuatorLimits,
    previous: np.ndarray | None,
    sign: str,
) -> tuple[PreloadSolution, PreloadProblem, str]:
    """One optimiser step: the solution, its problem and the sign pattern from now on."""
    problem = PreloadProblem(a, B, limits, previous, sign)
    solution = strategy.solve(problem)
    if sign == "auto":
        # Eq. 1 fixes each leg's sign for the whole task: the first tick chooses it.
        sign = "compression" if task_sign(solution.leg_forces) > 0 else "tension"
    return solution, problem, sign


def ballscrew_velocity(
    target: float, previous_target: float, position: float, gain: float, tick: float, limit: float
) -> float:
    """Position loop for a velocity-mode drive: feed-forward of the target's rate plus
    ``gain`` (1/s) times the position error, clamped to ``+-limit`` (m/s)."""
    velocity = (target - previous_target) / tick + gain * (target - position)
    return min(max(velocity, -limit), limit)


class ControlTick:
    """The tick with what it carries between calls: the previous preload, the sign
    pattern, Eq. 22's state and the last ballscrew target."""

    def __init__(
        self,
        model,
        strategy: Strategy,
        limits: ActuatorLimits,
        params: RedundantLegParams,
        tick: float,
        position_gain: float,
        max_velocity: float,
    ):
        self.model = model
        self.strategy = strategy
        self.limits = limits
        self.force = ForceController(params, tick)
        self.stiffness = params.stiffness_estimate
        self.tick = tick
        self.position_gain = position_gain
        self.max_velocity = max_velocity
        self.previous: np.ndarray | None = None
        self.sign = "auto"
        self.target = 0.0

    def start(self, measured_preload: float, redundant_change: float) -> None:
        """Begin at rest: the force loop holds the spring compression the preload shows."""
        self.force.reset(measured_preload / self.stiffness)
        self.target = self.force.delta + redundant_change

    def __call__(self, desired: Desired, measurement: Measurement) -> TickOutput:
        affine = self.model.affine(
            desired.pose[None], desired.twist[None], desired.accel[None], measurement.wrench[None]
        )
        a, B = affine.a[0], affine.B[0]
        solution, problem, self.sign = solve_preload(
            self.strategy, a, B, self.limits, self.previous, self.sign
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
