r"""The preload optimisation problem of Eqs. 16-18, its solution and the strategy interface.

A strategy never sees the robot: it gets the affine leg-force model of Eq. 15,

.. math:: f = a + B f_r, \qquad a \in \mathbb{R}^6,\; B \in \mathbb{R}^{6 \times m},

the actuator limits and the previous preload, and returns a preload. The problem is

.. math::

    \min_{f_r} L = \|(f_1, \dots, f_6, f_r)\|_2 \quad (16)

subject to one of the two sign patterns of Eq. 17, written :math:`\sigma = \pm 1` (all six
legs in compression or all six in tension), tightened to the safe zone of Eq. 18,

.. math:: f_{bt} + f_{sm} \le \sigma f_i \le f_{max} - f_{sm}, \quad i = 1..6, \quad (18)

and the redundant actuator's own range :math:`r_{min} \le |f_{r,j}| \le r_{max}` with the
signs it may take. Strategies implement :class:`Strategy` and are plugins
(:mod:`stewart_apc.preload.registry`); the helpers they share test the safe zone
(:mod:`~stewart_apc.preload.safe_zone`), split the redundant range at its sign gap
(:mod:`~stewart_apc.preload.sign_boxes`) and find the least violating preload
(:mod:`~stewart_apc.preload.least_violation`).

A problem may carry a :class:`PreloadPreview`: the affine models of the ticks to come, known
in advance when the trajectory is prescribed. Strategies that plan over a horizon read it
(:meth:`Strategy.preview_length` says how many ticks they want); the others ignore it.
"""

from __future__ import annotations

import enum
import math
import time
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from stewart_apc.arrays import FloatArray
from stewart_apc.dynamics.affine import AffineForces
from stewart_apc.errors import InputError
from stewart_apc.model.description import ActuatorLimits, check_limits
from stewart_apc.preload.safe_zone import redundant_ranges, redundant_violation, safe_margin

SIGN_PATTERNS = ("auto", "compression", "tension")


class Status(enum.Enum):
    """How a preload relates to the safe zone of Eq. 18.

    ``optimal``: the strategy solved the problem as posed (step limit included when on);
    ``safe``: every leg in the safe zone, optimality not claimed; ``danger``: a safe preload
    exists but the returned one leaves some leg outside the safe zone (a step limit that
    cannot reach it, a search that did not find it); ``infeasible``: no allowed preload puts
    every leg in the safe zone, and the returned one is the least violating.
    """

    OPTIMAL = "optimal"
    SAFE = "safe"
    DANGER = "danger"
    INFEASIBLE = "infeasible"


@dataclass(frozen=True)
class PreloadPreview:
    """The forecast ``f = a_j + B_j f_r`` of the ticks after the current one, nearest first:
    ``a`` (H, 6) and ``B`` (H, 6, m), from the prescribed trajectory and the environment
    model (or the last cycle of a repeated test).

    ``motion`` (H + 1, m), optional: what the platform's motion of each redundant leg adds
    to the preload the leg reaches by the end of the current tick and of each previewed
    one (N). The leg's length change :math:`x_s` and its rate drive the spring and damper
    of Eq. 21 whatever the command, and its force loop (Eq. 22) only corrects them after
    the fact; the loop being linear, the part they cause is the loop run on the
    prescribed motion with the command held, minus the held command, and it adds to the
    response to the commands. ``None``: the motion left out (the legs taken at rest)."""

    a: FloatArray
    B: FloatArray
    motion: FloatArray | None = None

    def __post_init__(self) -> None:
        a = _finite_array(self.a, "preview.a")
        B = _finite_array(self.B, "preview.B")
        if a.ndim != 2 or a.shape[1] != 6:
            raise InputError("preview.a", f"shape {a.shape}", "expected shape (H, 6)")
        if B.ndim != 3 or B.shape[:2] != a.shape or B.shape[2] < 1:
            raise InputError(
                "preview.B", f"shape {B.shape}", f"expected shape ({a.shape[0]}, 6, m)"
            )
        object.__setattr__(self, "a", a)
        object.__setattr__(self, "B", B)
        if self.motion is not None:
            motion = _finite_array(self.motion, "preview.motion")
            expected = (a.shape[0] + 1, B.shape[2])
            if motion.shape != expected:
                raise InputError(
                    "preview.motion", f"shape {motion.shape}", f"expected shape {expected}"
                )
            object.__setattr__(self, "motion", motion)

    def __len__(self) -> int:
        return int(self.a.shape[0])


@dataclass(frozen=True)
class PreloadProblem:
    """One tick of Eqs. 16-18: ``f = a + B f_r`` with the limits and the previous preload.

    ``sign`` selects the patterns of Eq. 17: ``"auto"`` considers both, ``"compression"``
    or ``"tension"`` one. ``previous`` is last tick's preload (``None`` before the first
    tick: strategies then start from ``limits.initial``). ``step_limit`` bounds
    ``|f_r - previous|`` by ``limits.step`` when true; ``None`` leaves it to the strategy's
    own default (:attr:`Strategy.step_limit_default`). ``preview`` optionally forecasts the
    ticks that follow (:class:`PreloadPreview`); ``None`` poses this tick alone.
    :meth:`solution` evaluates the cost of Eq. 16 and the margin of Eq. 18 of a preload.

    :implements: Eqs. 16, 17
    """

    a: FloatArray
    B: FloatArray
    limits: ActuatorLimits
    previous: FloatArray | None = None
    sign: str = "auto"
    step_limit: bool | None = None
    preview: PreloadPreview | None = None
    patterns: tuple[float, ...] = field(init=False, repr=False, compare=False)
    redundant_ranges: tuple[tuple[float, float], ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        a = _finite_array(self.a, "a")
        B = _finite_array(self.B, "B")
        if a.shape != (6,):
            raise InputError("a", a.tolist(), f"expected shape (6,), got {a.shape}")
        if B.ndim != 2 or B.shape[0] != 6 or B.shape[1] < 1:
            raise InputError("B", B.tolist(), f"expected shape (6, m) with m >= 1, got {B.shape}")
        previous = self.previous
        if previous is not None:
            previous = _finite_array(previous, "previous")
            if previous.shape != (B.shape[1],):
                raise InputError(
                    "previous", previous.tolist(), f"expected shape ({B.shape[1]},) to match B"
                )
        if self.sign not in SIGN_PATTERNS:
            raise InputError("sign", self.sign, f"must be one of {', '.join(SIGN_PATTERNS)}")
        if self.step_limit not in (None, True, False):
            raise InputError("step_limit", self.step_limit, "must be true, false or None")
        preview = self.preview
        if preview is not None:
            if not isinstance(preview, PreloadPreview):
                raise InputError("preview", preview, "must be a PreloadPreview or None")
            if preview.B.shape[2] != B.shape[1]:
                raise InputError(
                    "preview.B",
                    f"shape {preview.B.shape}",
                    f"expected m = {B.shape[1]} redundant legs to match B",
                )
        check_limits(self.limits)
        object.__setattr__(self, "a", a)
        object.__setattr__(self, "B", B)
        object.__setattr__(self, "previous", previous)
        object.__setattr__(self, "patterns", _PATTERNS[self.sign])
        object.__setattr__(self, "redundant_ranges", redundant_ranges(self.limits))

    @classmethod
    def from_affine(
        cls,
        affine_sample: AffineForces,
        limits: ActuatorLimits,
        previous: FloatArray | None = None,
        sign: str = "auto",
        step_limit: bool | None = None,
        preview: PreloadPreview | None = None,
    ) -> PreloadProblem:
        """The problem for one sample (``N = 1``) of a dynamics model's output."""
        if len(affine_sample) != 1:
            raise InputError(
                "affine_sample",
                f"N = {len(affine_sample)}",
                "expected one sample (N = 1); index the batch first, e.g. affine[k]",
            )
        return cls(
            affine_sample.a[0], affine_sample.B[0], limits, previous, sign, step_limit, preview
        )

    @property
    def m(self) -> int:
        return int(self.B.shape[1])

    @property
    def start(self) -> FloatArray:
        """Where the step limit is measured from: the previous preload, or the initial one."""
        if self.previous is not None:
            return self.previous
        return np.full(self.m, self.limits.initial)

    @property
    def safe_bounds(self) -> tuple[float, float]:
        """``(f_bt + f_sm, f_max - f_sm)``: the bounds on ``sigma f_i`` of Eq. 18."""
        lim = self.limits
        return lim.threshold + lim.margin, lim.max_force - lim.margin

    def uses_step_limit(self, default: bool) -> bool:
        return default if self.step_limit is None else self.step_limit

    def leg_forces(self, preload: FloatArray) -> FloatArray:
        """Eq. 15: ``a + B f_r``."""
        forces: FloatArray = self.a + self.B @ np.asarray(preload, dtype=float)
        return forces

    def solution(
        self,
        preload: FloatArray,
        status: Status,
        strategy: str,
        started: float,
        extras: dict[str, Any] | None = None,
    ) -> PreloadSolution:
        """Evaluate ``preload`` (forces, margin, cost, violation) into a solution; the solve
        time runs from ``started`` (a :func:`time.perf_counter` reading)."""
        preload = np.array(preload, dtype=float).reshape(self.m)
        forces = self.leg_forces(preload)
        margin = safe_margin(forces.tolist(), self)
        violation = 0.0
        if status is Status.INFEASIBLE:
            violation = max(0.0, -margin, redundant_violation(preload, self))
        return PreloadSolution.of(
            preload,
            forces,
            status,
            margin,
            math.sqrt(float(forces @ forces + preload @ preload)),
            time.perf_counter() - started,
            violation,
            strategy,
            extras or {},
        )


@dataclass(frozen=True)
class PreloadSolution:
    """A strategy's answer for one tick.

    ``margin`` is the smallest distance of any of legs 1-6 to the boundary of the safe zone
    (Eq. 18) under the better sign pattern, negative outside it; ``cost`` is Eq. 16;
    ``violation_N`` is zero unless ``status`` is infeasible, and then how far (N) the least
    violating preload, which is what ``preload`` holds, leaves some leg outside the safe zone.
    """

    preload: FloatArray
    leg_forces: FloatArray
    status: Status
    margin: float
    cost: float
    solve_time_s: float
    violation_N: float
    strategy: str
    extras: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def of(
        cls,
        preload: FloatArray,
        leg_forces: FloatArray,
        status: Status,
        margin: float,
        cost: float,
        solve_time_s: float,
        violation_N: float,
        strategy: str,
        extras: dict[str, Any] | None = None,
    ) -> PreloadSolution:
        """The solution with these fields, as ``PreloadSolution(...)`` builds it, set in one
        update of the instance dictionary: the frozen ``__init__`` pays an
        ``object.__setattr__`` per field, half a strategy's solve time on the microsecond path."""
        solution = object.__new__(cls)
        solution.__dict__.update(
            preload=preload,
            leg_forces=leg_forces,
            status=status,
            margin=margin,
            cost=cost,
            solve_time_s=solve_time_s,
            violation_N=violation_N,
            strategy=strategy,
            extras={} if extras is None else extras,
        )
        return solution

    @property
    def found(self) -> bool:
        """True when every leg is in the safe zone."""
        return self.status is Status.OPTIMAL or self.status is Status.SAFE


class Strategy(ABC):
    """A preload strategy: ``PreloadProblem`` in, ``PreloadSolution`` out.

    Subclasses set ``name`` (the entry-point name) and ``summary`` (one line), take their
    options as keyword arguments (bad ones raise :class:`InputError`) and keep state between
    ticks only where their method needs it.
    """

    name: ClassVar[str]
    summary: ClassVar[str]
    step_limit_default: ClassVar[bool] = False

    @abstractmethod
    def solve(self, problem: PreloadProblem) -> PreloadSolution:
        """The preload for one tick."""

    def preview_length(self) -> int:
        """How many ticks after the current one the strategy plans over: the length of the
        :class:`PreloadPreview` a caller that knows the trajectory should pass (0: none)."""
        return 0


_PATTERNS = {"auto": (1.0, -1.0), "compression": (1.0,), "tension": (-1.0,)}


def _finite_array(value: Any, name: str) -> FloatArray:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(name, value, "must be an array of numbers") from None
    if not np.isfinite(arr).all():
        raise InputError(name, arr.tolist(), "must be finite (found NaN or inf)")
    arr.flags.writeable = False
    return arr
