r"""Section 5: the physical experiment, closed loop (Fig. 16, Table 7).

The platform deforms a stiff polymer specimen through one of the load cases of
:data:`~stewart_apc.model.trajectories.EXPERIMENT_CASES` while six ballscrew legs with backlash
track the desired pose under dual-loop PID (:mod:`stewart_apc.sim.ballscrew`, 10 kHz). The
preload against backlash comes either from a dead mass on the platform (``dmp``) or from the
redundant leg under active preload control (``apc``): every 100 Hz tick the strategy solves
Eqs. 16-18 on the latest load-cell sample (200 Hz, noisy) and the redundant leg's force loop
(Eq. 22 around Eqs. 19-21, :class:`~stewart_apc.control.force_control.RedundantLegLoop`) tracks it.

The platform's rigid-body dynamics come from the Pinocchio tree of
:mod:`stewart_apc.model.multibody`, projected onto the platform coordinates as
:mod:`stewart_apc.dynamics.rigid` does: with :math:`\dot q = G V`,

.. math:: M_{red} = G^T M_{tree} G, \qquad h = G^T \tau_{rnea}(q, \dot q, \dot G V),

so that :math:`M_{red}\dot V + h = J^T f + J_7^T f_7 + W_{spec}` (:class:`ReducedDynamics`).
Approximations: :math:`M_{red}` and :math:`h` are evaluated along the *desired* states,
every :data:`DYNAMICS_STRIDE` ticks (0.1 s) and linearly in between, and held over each
tick's 10 ms. The actual pose differs from the desired by micrometres (tens of micrometres
in a backlash limit cycle) and the motion is slow (under 0.7 mm/s at the legs), so both
change by parts in 10^5 or less; the linear interpolation's error over 0.1 s is of the
order of the square of that. The leg Jacobians, lengths and the specimen's wrench are
evaluated exactly at each tick's actual pose (:func:`~stewart_apc.sim.ballscrew.reanchor`),
and the pose is integrated in the kernel from there.

What the rig records as its pose error is the forward kinematics of its six linear encoders
(``pose_measurement="encoders"``): the kernel keeps each leg's last reading, noise and
count included, and :math:`J^{-1}` at the desired pose turns the readings' errors into the
pose error (first order: the readings' errors are micrometres, the neglected term
1e-11 m). ``"actual"`` is the platform's true pose, what a separate sensor would see.
docs/experiment-calibration.md says which the paper's Table 7 is, and why.

Choices the paper leaves open, and why:

- Specimen stiffness (N/mm, N m/deg) :data:`SPECIMEN_STIFFNESS`: Table 7's maximum load over
  each case's amplitude (100 N / 1 mm, 120 N / 1 mm, 500 N / 0.4 mm, 45 N m / 6 deg,
  27 N m / 6 deg), the bending stiffness for both axes; damping ``k * 2 ms`` (a polymer's
  loss, a corner near 80 Hz).
- The load cell adds uniform noise of +-6 N and +-0.3 N m (Section 5's band) to the
  specimen wrench, sampled at 200 Hz; the 100 Hz tick reads the latest sample.
- Limits (Table 6): :func:`experiment_limits` replaces ``f_bt = 80 N``, ``f_sm = 20 N``
  and the redundant range 150-1000 N, one-sided (the shock absorber's linear range:
  compression in the upper space, tension in the inner), in the platform's own
  :class:`~stewart_apc.model.description.ActuatorLimits`.
- Redundant leg: :data:`~stewart_apc.control.redundant_leg.TABLE_6` with gravity taken along the
  platform's own redundant leg; the preload the force loop feeds back is the shock absorber's
  travel times its stiffness, as on the rig. Its own masses live in Eqs. 19-21, so the tree
  carries a massless redundant leg. Within a tick, the preload on the platform moves
  linearly from the previous tick's value to the leg's value at the tick's end.
- Dead mass: 180 N, a point mass at the platform's centre of gravity (or ``dead_mass_offset``
  from it), combined with the tree's platform body (:func:`plant_platform`); under ``dmp``
  the redundant leg is absent (massless, no force), as the rig ran without it.
- ``extra_mass``: weight the legs carry that the controller's model does not know (0 by
  default; :mod:`stewart_apc.sim.sensitivity` moves it).
- The run starts at rest at home in static equilibrium and holds there ``settle`` seconds
  before the protocol; the statistics cover the protocol only.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any, cast

import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation

from stewart_apc.arrays import FloatArray
from stewart_apc.control.control_tick import solve_preload
from stewart_apc.control.force_control import RedundantLegLoop
from stewart_apc.control.redundant_leg import TABLE_6, RedundantLegParams
from stewart_apc.dynamics import make_model
from stewart_apc.dynamics.rigid import platform_force
from stewart_apc.errors import InputError
from stewart_apc.model.description import ActuatorLimits, Platform
from stewart_apc.model.environment import StiffEnvironment
from stewart_apc.model.kinematics import leg_geometry, leg_motion
from stewart_apc.model.multibody import ChainState, Multibody, chain_state, load_multibody
from stewart_apc.model.pose import DEG
from stewart_apc.model.trajectories import LoadCase, platform_trajectory
from stewart_apc.model.urdf import write_urdf
from stewart_apc.preload.efficiency import preload_ratios
from stewart_apc.preload.problem import PreloadProblem, Strategy
from stewart_apc.preload.registry import load_strategy
from stewart_apc.sim.ballscrew import (
    INNER_I,
    L_LINEAR_PHASE,
    L_MOTOR_PHASE,
    L_OFFSET,
    L_RIPPLE_PHASE,
    L_ZERO,
    P_COULOMB,
    P_KIV,
    P_KPO,
    P_LINEAR_COUNT,
    P_LINEAR_NOISE,
    P_MOTOR_COUNT,
    P_PERIOD,
    P_RIPPLE,
    STATE_SIZE,
    TWIST,
    BallscrewParams,
    HeldTick,
    ServoGains,
    advance_tick,
    control_sample,
    held_vector,
    pack_params,
    reanchor,
    seed_kernel,
)
from stewart_apc.sim.force_tracking import leg_parameters
from stewart_apc.timeseries import WRENCH_COLUMNS

PRELOADS = ("dmp", "apc")
SPECIMEN_STIFFNESS = (100.0, 120.0, 1250.0, 7.5, 7.5, 4.5)
"""N/mm (x, y, z) and N m/deg (rx, ry, rz): Table 7's maximum loads over the amplitudes."""
LOAD_CELL_NOISE = (6.0, 6.0, 6.0, 0.3, 0.3, 0.3)
"""Half-width (N, N m) of the load cell's uniform noise (Section 5: about +-6 N, +-0.3 N m)."""
ARCSEC = DEG / 3600.0
AXES = ("tx", "ty", "tz", "rx", "ry", "rz")

TABLE_7 = {
    "shear-x": (100.0, (6.40, 4.92, 1.87, 6.02, 4.08, 6.23), (2.04, 1.19, 0.63, 1.27, 0.89, 1.70)),
    "shear-y": (120.0, (2.51, 6.40, 1.32, 4.17, 3.44, 3.52), (1.90, 2.61, 0.84, 2.03, 2.14, 1.85)),
    "compression-z": (
        500.0,
        (18.68, 18.28, 9.87, 18.64, 27.44, 17.20),
        (1.97, 2.05, 0.73, 1.69, 1.80, 1.86),
    ),
    "bending-x": (
        45.0,
        (6.34, 14.16, 3.01, 10.50, 7.81, 10.53),
        (4.70, 3.79, 1.09, 2.95, 2.91, 3.85),
    ),
    "bending-y": (45.0, (9.66, 7.53, 3.28, 7.37, 8.25, 8.00), (3.14, 4.14, 1.22, 3.19, 2.96, 3.40)),
    "torsion-z": (
        27.0,
        (10.39, 7.63, 3.03, 10.47, 13.32, 7.42),
        (4.06, 4.00, 1.38, 2.77, 3.27, 4.31),
    ),
}
"""The paper's Table 7: max load (N or N m), RMS errors (um x3, arcsec x3) under DMP and APC."""


POSE_MEASUREMENTS = ("actual", "encoders")


@dataclass(frozen=True)
class ExperimentSettings:
    """Everything the experiment simulation needs besides the platform and the load case.

    ``redundant`` None takes :data:`TABLE_6` with gravity along the platform's redundant
    leg. ``dead_mass`` is the dead-mass preload's weight (N), its centre of gravity
    ``dead_mass_offset`` (m, in o) from the platform's. ``extra_mass`` (kg, may be
    negative) is weight at the platform's centre of gravity that the legs carry but the
    controller's model does not know (load cell, fixtures, a description's error), under
    either preload. ``tick`` (s) is the period of the optimiser and the force loop;
    ``settle`` (s) the hold at home before the protocol. ``pose_measurement`` says what
    :attr:`ExperimentRun.pose_error` is: ``actual`` the platform's pose, ``encoders`` the
    forward kinematics of the linear encoders' readings (what the rig records).
    """

    leg: BallscrewParams = field(default_factory=BallscrewParams)
    servo: ServoGains = field(default_factory=ServoGains)
    redundant: RedundantLegParams | None = None
    specimen_stiffness: tuple[float, ...] = SPECIMEN_STIFFNESS
    specimen_damping_time: float = 2e-3
    dead_mass: float = 180.0
    dead_mass_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    extra_mass: float = 0.0
    noise: tuple[float, ...] = LOAD_CELL_NOISE
    load_cell_rate: float = 200.0
    tick: float = 0.01
    settle: float = 0.5
    strategy: str = "interval"
    model: str = "static"
    seed: int = 0
    pose_measurement: str = "actual"

    def __post_init__(self) -> None:
        for name in ("specimen_damping_time", "dead_mass", "settle"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise InputError(name, value, "must be a finite non-negative number")
        if not (isinstance(self.extra_mass, int | float) and math.isfinite(self.extra_mass)):
            raise InputError("extra_mass", self.extra_mass, "must be a finite mass (kg)")
        offset = np.asarray(self.dead_mass_offset, dtype=float)
        if offset.shape != (3,) or not np.all(np.isfinite(offset)):
            raise InputError("dead_mass_offset", self.dead_mass_offset, "expected 3 finite values")
        for name in ("specimen_stiffness", "noise"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (6,) or not np.all(np.isfinite(value)) or np.any(value < 0):
                raise InputError(name, getattr(self, name), "expected 6 finite values >= 0")
        if self.pose_measurement not in POSE_MEASUREMENTS:
            raise InputError(
                "pose_measurement",
                self.pose_measurement,
                f"must be one of {', '.join(POSE_MEASUREMENTS)}",
            )
        if not (math.isfinite(self.tick) and self.tick > 0):
            raise InputError("tick", self.tick, "must be a positive period (s)")
        kinematics = self.tick / 1e-3
        if abs(kinematics - round(kinematics)) > 1e-9 or round(kinematics) < 1:
            raise InputError("tick", self.tick, "must be a whole number of 1 ms kinematics samples")
        samples = 1e-3 * self.servo.rate
        if abs(samples - round(samples)) > 1e-9 or round(samples) < 1:
            raise InputError("rate", self.servo.rate, "must be a whole multiple of 1 kHz")
        per_sample = self.tick * self.load_cell_rate
        if abs(per_sample - round(per_sample)) > 1e-9 or round(per_sample) < 1:
            raise InputError(
                "load_cell_rate", self.load_cell_rate, "needs a whole number of samples per tick"
            )


def redundant_leg_pushes(platform: Platform) -> bool:
    """Whether the redundant leg compresses legs 1-6 by pushing (upper space, positive
    ratios of Eq. 15) or by pulling (inner space, negative ratios)."""
    return bool(preload_ratios(platform, platform.home)[0, :, 0].sum() > 0.0)


def experiment_limits(platform: Platform) -> ActuatorLimits:
    """Table 6's limits in the platform's own: ``f_bt = 80 N``, ``f_sm = 20 N``, the
    redundant leg one-sided between 150 N and 1000 N (the shock absorber's linear range),
    starting from 150 N: in compression where it pushes legs 1-6 into compression (the
    paper's upper-space rig), in tension where it must pull to do so (the inner space)."""
    pushes = redundant_leg_pushes(platform)
    return replace(
        platform.limits,
        threshold=80.0,
        margin=20.0,
        redundant_min=150.0,
        redundant_max=1000.0,
        redundant_sign="compression" if pushes else "tension",
        initial=150.0 if pushes else -150.0,
    )


def redundant_params(platform: Platform) -> RedundantLegParams:
    """Table 6's redundant leg with gravity along this platform's redundant leg at home, its
    preload range on the side :func:`experiment_limits` chooses."""
    low, high = TABLE_6.preload_limits
    limits = (low, high) if redundant_leg_pushes(platform) else (-high, -low)
    return replace(leg_parameters(platform, TABLE_6), preload_limits=limits)


class ReducedDynamics:
    r"""The platform's dynamics in its own coordinates (module docstring):
    :math:`M_{red} = G^T M_{tree} G` and :math:`h = G^T \tau_{rnea}(q, \dot q, \dot G V)`,
    gravity of platform and legs included, for one pose and twist of o in O."""

    def __init__(self, platform: Platform):
        self.multibody: Multibody = load_multibody(write_urdf(platform))
        self.model = self.multibody.model
        self.model.gravity = pin.Motion(np.asarray(platform.gravity, dtype=float), np.zeros(3))
        self.data = self.model.createData()
        legs = self.multibody.legs
        if legs is None:
            raise InputError("multibody", self.model.name, "is not a Stewart tree with legs")
        self._leg_v = legs.leg_v
        self._force_v = legs.platform_v[:3]
        self._moment_v = legs.platform_v[3:]
        self._length_q = legs.leg_q[:, 2]
        self._G = np.zeros((self.model.nv, 6))
        self._diagonal = np.diag_indices(self.model.nv)

    def __call__(self, pose: np.ndarray, twist: np.ndarray) -> PlatformDynamics:
        """:class:`PlatformDynamics` at a pose ``(6,)`` and twist ``(6,)``."""
        mass, bias, state = self._evaluate(pose[None], twist[None])
        return PlatformDynamics(
            mass=mass[0],
            bias=bias[0],
            jacobian=state.rows[0, :, 2, :],
            lengths=state.q[0][self._length_q],
        )

    def along(self, poses: np.ndarray, twists: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(mass (N, 6, 6), bias (N, 6))`` at poses and twists ``(N, 6)``."""
        mass, bias, _ = self._evaluate(poses, twists)
        return mass, bias

    def _evaluate(
        self, poses: FloatArray, twists: FloatArray
    ) -> tuple[FloatArray, FloatArray, ChainState]:
        state = chain_state(self.multibody, poses, twists, np.zeros_like(twists))
        n = len(state.q)
        tau = np.empty((n, self.model.nv))
        mass = np.empty((n, 6, 6))
        G = self._G
        rows = self._leg_v.ravel()
        for k in range(n):
            q = state.q[k]
            tau[k] = pin.rnea(self.model, self.data, q, state.v[k], state.a[k])
            # crba fills the upper triangle
            M = np.triu(pin.crba(self.model, self.data, q))
            M += M.T
            M[self._diagonal] *= 0.5
            G[rows] = state.rows[k].reshape(-1, 6)
            RT = state.R[k].T
            G[self._force_v, :3] = RT
            G[self._moment_v, 3:] = RT
            mass[k] = G.T @ M @ G
        bias = platform_force(state, tau, self._leg_v, self._force_v, self._moment_v)
        return mass, bias, state


@dataclass(frozen=True)
class PlatformDynamics:
    """``mass`` (6, 6) :math:`M_{red}`, ``bias`` (6,) :math:`h`, and the legs' Jacobian
    ``(6 + m, 6)`` and lengths ``(6 + m,)`` that come with them (the actuator rows of G)."""

    mass: np.ndarray
    bias: np.ndarray
    jacobian: np.ndarray
    lengths: np.ndarray


@dataclass(frozen=True)
class ExperimentRun:
    """One run's time series at 1 kHz over the protocol (``t`` from 0): ``pose_error``
    (N, 6) actual minus desired (m, and the rotation vector in rad), ``leg_forces`` (N, 6),
    ``wrench`` (N, 6) the specimen's; ``measured`` (M, 6) the load-cell samples with their
    times ``t_measured``; per tick ``t_tick``, ``preload_desired`` and ``preload``. Per leg
    over the protocol, ``sign_changes`` (the load crossing the gap to the other flank) and
    ``contact_openings`` (a loaded flank coming free: with no sign change, the nut bouncing
    on its flank, a backlash limit cycle that stays on one side)."""

    case: str
    preload_method: str
    axis: int
    t: np.ndarray
    pose_error: np.ndarray
    actual_error: np.ndarray
    encoder_error: np.ndarray
    leg_forces: np.ndarray
    wrench: np.ndarray
    t_measured: np.ndarray
    measured: np.ndarray
    t_tick: np.ndarray
    preload_desired: np.ndarray
    preload: np.ndarray
    sign_changes: np.ndarray
    contact_openings: np.ndarray
    min_abs_leg_force: float
    threshold: float

    @property
    def rms_um(self) -> FloatArray:
        rms: FloatArray = np.sqrt(np.mean(self.pose_error[:, :3] ** 2, axis=0)) / 1e-6
        return rms

    @property
    def rms_arcsec(self) -> FloatArray:
        rms: FloatArray = np.sqrt(np.mean(self.pose_error[:, 3:] ** 2, axis=0)) / ARCSEC
        return rms

    @property
    def max_load(self) -> float:
        """Largest ``|load|`` on the case's axis (N or N m) at the interaction point."""
        return float(np.abs(self.wrench[:, self.axis]).max())

    def summary(self) -> dict[str, Any]:
        return {
            "case": self.case,
            "preload": self.preload_method,
            "rms_um": [round(float(v), 3) for v in self.rms_um],
            "rms_arcsec": [round(float(v), 3) for v in self.rms_arcsec],
            "min_abs_leg_force": round(self.min_abs_leg_force, 3),
            "leg_sign_changes": int(self.sign_changes.sum()),
            "contact_openings": int(self.contact_openings.sum()),
            "max_load": round(self.max_load, 3),
        }

    def columns(self) -> dict[str, np.ndarray]:
        """Flat 1 kHz columns; the tick and load-cell series are held to the 1 kHz grid."""
        cols = {"t_s": self.t}
        for j, name in enumerate(("ex_m", "ey_m", "ez_m", "erx_rad", "ery_rad", "erz_rad")):
            cols[name] = self.pose_error[:, j]
        for j in range(6):
            cols[f"leg_{j + 1}_N"] = self.leg_forces[:, j]
        held_meas = _hold(self.t_measured, self.t)
        held_tick = _hold(self.t_tick, self.t)
        for j, name in enumerate(WRENCH_COLUMNS):
            cols[name] = self.wrench[:, j]
            cols[f"measured_{name}"] = self.measured[held_meas, j]
        cols["preload_desired_N"] = self.preload_desired[held_tick]
        cols["preload_N"] = self.preload[held_tick]
        return cols


def _hold(times: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Index of the latest sample of ``times`` at or before each of ``at``."""
    return np.clip(np.searchsorted(times, at + 1e-12, side="right") - 1, 0, len(times) - 1)


def plant_platform(
    platform: Platform,
    preload: str,
    dead_mass: float,
    dead_mass_offset: tuple[float, float, float] = (0.0, 0.0, 0.0),
    extra_mass: float = 0.0,
) -> Platform:
    """The platform the legs carry: a massless redundant leg (its masses are in Eqs. 19-21),
    ``extra_mass`` (kg) at the platform's centre of gravity and, under ``dmp``, the dead
    mass (weight ``dead_mass`` N, a point mass ``dead_mass_offset`` m from that centre, in
    o), combined into one rigid body by the parallel-axis theorem."""
    if not platform.platform_mass > 0:
        raise InputError("platform_mass", platform.platform_mass, "must be positive")
    legs = platform.leg
    if legs.cylinder_mass < 0 or legs.piston_mass < 0:
        raise InputError("leg mass", (legs.cylinder_mass, legs.piston_mass), "must not be negative")
    if not platform.platform_mass + extra_mass > 0:
        raise InputError(
            "extra_mass", extra_mass, f"leaves no platform ({platform.platform_mass} kg)"
        )
    com = np.asarray(platform.platform_com, dtype=float)
    bodies = [(platform.platform_mass + extra_mass, com, np.asarray(platform.platform_inertia))]
    if preload == "dmp" and dead_mass > 0:
        g = float(np.linalg.norm(platform.gravity))
        if g == 0:
            raise InputError("dead_mass", dead_mass, "a dead mass needs gravity")
        offset = com + np.asarray(dead_mass_offset, dtype=float)
        bodies.append((dead_mass / g, offset, np.zeros((3, 3))))
    mass = sum(m for m, _, _ in bodies)
    # A sum of (3,) arrays: numpy's stubs type ``sum`` of arrays as ``ndarray | int``.
    centre = cast(FloatArray, sum(m * c for m, c, _ in bodies) / mass)
    inertia = sum(
        I + m * (np.dot(c - centre, c - centre) * np.eye(3) - np.outer(c - centre, c - centre))
        for m, c, I in bodies
    )
    return replace(
        platform,
        redundant_leg=platform.redundant_leg.without_mass(),
        platform_mass=mass,
        platform_com=centre,
        platform_inertia=inertia,
    )


@dataclass(frozen=True)
class _Start:
    """The static equilibrium at home the run starts from."""

    state: np.ndarray
    legs: np.ndarray
    forces: np.ndarray
    preload: float


def simulate_experiment(
    platform: Platform,
    case: LoadCase,
    preload: str = "apc",
    settings: ExperimentSettings | None = None,
    strategy: Strategy | None = None,
    progress: Callable[[int, int], object] | None = None,
) -> ExperimentRun:
    """Run ``case`` closed loop with the ``dmp`` or ``apc`` preload (module docstring).

    ``strategy`` overrides ``settings.strategy`` (a loaded plugin with its options).
    Raises :class:`InputError` before running for bad parameters, unstable servo gains, or
    a plant step too coarse for the stiffest mode.
    """
    settings = settings or ExperimentSettings()
    if preload not in PRELOADS:
        raise InputError("preload", preload, f"must be one of {', '.join(PRELOADS)}")
    plant = plant_platform(
        platform, preload, settings.dead_mass, settings.dead_mass_offset, settings.extra_mass
    )
    dynamics = ReducedDynamics(plant)
    env = StiffEnvironment.from_edge(plant, list(settings.specimen_stiffness))
    damping = env.stiffness * settings.specimen_damping_time
    limits = experiment_limits(platform)
    apc = preload == "apc"
    if apc:
        strategy = strategy or load_strategy(settings.strategy)
        red_params = settings.redundant or redundant_params(plant)
    leg, servo = settings.leg, settings.servo
    params = pack_params(leg, servo)

    tick, ms = settings.tick, 1e-3
    per_tick = round(tick / ms)
    n_settle = round(settings.settle / tick)
    n_ticks = n_settle + math.ceil(case.duration / tick - 1e-9)
    t0 = -n_settle * tick
    # Desired states on the 1 kHz grid (the kinematics loop), from the start to one
    # sample past the end; before t = 0 the haversine holds home at rest.
    t_ms = t0 + ms * np.arange(n_ticks * per_tick + 1)
    pose_d, twist_d, accel_d = platform_trajectory(plant, case, np.maximum(t_ms, 0.0))
    geo_d = leg_geometry(plant, pose_d)
    lengths_d = np.ascontiguousarray(geo_d.lengths[:, :6])
    jacobian_d = geo_d.jacobian
    rates_d = np.ascontiguousarray(np.einsum("nij,nj->ni", jacobian_d[:, :6], twist_d))

    home = leg_geometry(plant, plant.home)
    rest = dynamics(plant.home, np.zeros(6))
    M0, h0 = rest.mass, rest.bias
    J_home = home.jacobian[0]
    _check_time_step(M0, J_home[:6], leg, servo, env.stiffness)

    tick_idx = np.arange(n_ticks) * per_tick
    if apc:
        # Eq. 14 for the redundant leg, at the ticks only.
        x_sdd = leg_motion(
            leg_geometry(plant, pose_d[tick_idx]), twist_d[tick_idx], accel_d[tick_idx]
        ).accelerations[:, 6]
        # The controller's model knows the description's masses, not the extra mass.
        model = make_model(settings.model, plant_platform(platform, preload, 0.0))
        zero = np.zeros((n_ticks, 6))
        base = model.affine(pose_d[tick_idx], twist_d[tick_idx], accel_d[tick_idx], zero)
        # Every model is affine in the wrench: its map is read off unit wrenches once.
        wrench_map = np.stack(
            [
                model.affine(pose_d[tick_idx], twist_d[tick_idx], accel_d[tick_idx], np.eye(6)[j]).a
                - base.a
                for j in range(6)
            ],
            axis=-1,
        )
        l7_home = home.lengths[0, 6]
        assert strategy is not None  # loaded above under apc
        first, _, sign = solve_preload(strategy, base.a[0], base.B[0], limits, None, "auto")
        preload0 = float(first.preload[0])
        loop = RedundantLegLoop(red_params, tick=tick, inner_steps=10, initial_preload=preload0)
    else:
        preload0 = 0.0

    rng = np.random.default_rng(settings.seed)
    start = _equilibrium(h0, J_home, preload0, home.lengths[0, :6], params, leg, rng)
    _check_servo(start, params, J_home, home.lengths[0, :6], M0, h0, env, damping, plant)
    seed_kernel(settings.seed)

    mass, bias = _dynamics_along(dynamics, pose_d[tick_idx], twist_d[tick_idx])
    inv_mass = np.linalg.inv(mass)

    noise = np.asarray(settings.noise, dtype=float)
    s = start.state.copy()
    last_sign = np.sign(start.forces)
    sign_changes = np.zeros(6, dtype=np.int64)
    loaded = start.forces != 0.0
    openings = np.zeros(6, dtype=np.int64)
    min_abs = np.array([np.inf])
    n_ms = n_ticks * per_tick
    rec_dx = np.empty((n_ms, 6))
    rec_force = np.empty((n_ms, 6))
    rec_wrench = np.empty((n_ms, 6))
    rec_reading = np.empty((n_ms, 6))
    anchors_t = np.empty((n_ticks, 3))
    anchors_R = np.empty((n_ticks, 3, 3))
    per_sample = round(tick * settings.load_cell_rate)
    sample_ms = [(k + 1) * per_tick // per_sample - 1 for k in range(per_sample)]
    measured = np.empty((n_ticks * per_sample, 6))
    draws = rng.uniform(-1.0, 1.0, (n_ticks * per_sample + 1, 6)) * noise
    preload_desired = np.zeros(n_ticks)
    preload_actual = np.zeros(n_ticks)
    latest = draws[-1]
    f7 = preload0
    previous = np.array([preload0])

    held = np.zeros(33)
    held[18:24] = env.stiffness
    held[24:30] = damping
    base_joints = np.ascontiguousarray(plant.all_base_joints)
    platform_joints = np.ascontiguousarray(plant.all_platform_joints)
    r_e = np.asarray(plant.interaction_point, dtype=float)
    R_home = np.ascontiguousarray(home.R[0])
    home_p = plant.home[:3] + R_home @ r_e
    anchor_t = plant.home[:3].copy()
    anchor_R = R_home.copy()
    J6 = np.empty((6, 6))
    lengths = np.empty(len(base_joints))
    J7 = held[6:12]
    twist = s[TWIST : TWIST + 6]
    for k in range(n_ticks):
        if k == n_settle:
            sign_changes[:] = 0
            openings[:] = 0
            min_abs[0] = np.inf
        reanchor(
            s,
            anchor_t,
            anchor_R,
            base_joints,
            platform_joints,
            r_e,
            home_p,
            R_home,
            held,
            J6,
            lengths,
        )
        held[0:6] = bias[k]
        f7_start = f7
        if apc:
            j = k * per_tick
            a = base.a[k] + wrench_map[k] @ latest
            assert strategy is not None  # loaded above under apc
            solution = strategy.solve(PreloadProblem(a, base.B[k], limits, previous, sign))
            previous = solution.preload
            preload_desired[k] = float(solution.preload[0])
            x_s = lengths[6] - l7_home
            measured_f7 = red_params.stiffness_estimate * (loop.plant.x_b - loop.plant.x_s)
            f7 = loop.step(
                preload_desired[k],
                geo_d.lengths[j, 6] - l7_home,
                x_s,
                float(J7 @ twist),
                float(x_sdd[k]),
                measured_f7,
            )
        preload_actual[k] = f7
        anchors_t[k] = anchor_t
        anchors_R[k] = anchor_R
        sl = slice(k * per_tick, (k + 1) * per_tick)
        advance_tick(
            s,
            params,
            start.legs,
            lengths_d[sl],
            rates_d[sl],
            f7_start,
            f7,
            held,
            inv_mass[k],
            J6,
            lengths[:6],
            last_sign,
            sign_changes,
            loaded,
            openings,
            min_abs,
            rec_dx[sl],
            rec_force[sl],
            rec_wrench[sl],
            rec_reading[sl],
        )
        first_sample = k * per_sample
        for n, m in enumerate(sample_ms):
            latest = rec_wrench[sl][m] + draws[first_sample + n]
            measured[first_sample + n] = latest
        if progress is not None:
            progress(k + 1, n_ticks)

    # Actual pose at each 1 kHz record: its tick's anchor plus the increment.
    owner = np.repeat(np.arange(n_ticks), per_tick)
    t_act = anchors_t[owner] + rec_dx[:, :3]
    R_act = Rotation.from_rotvec(rec_dx[:, 3:]).as_matrix() @ anchors_R[owner]
    R_des = geo_d.R[1:]
    actual = np.concatenate(
        [
            t_act - pose_d[1:, :3],
            Rotation.from_matrix(R_act @ np.swapaxes(R_des, 1, 2)).as_rotvec(),
        ],
        axis=1,
    )
    # Forward kinematics of the linear encoders' readings, to first order about the
    # desired pose: the readings' error is micrometres, the neglected term 1e-11 m.
    encoders = np.linalg.solve(jacobian_d[1:, :6], -rec_reading[..., None])[..., 0]
    keep = slice(n_settle * per_tick, None)
    t_rec = t_ms[1:]
    t_meas = np.concatenate(
        [t0 + k * tick + (np.array(sample_ms) + 1) * ms for k in range(n_ticks)]
    )
    kept_meas = t_meas >= -1e-12
    t_tick = t0 + tick * np.arange(n_ticks)
    kept_tick = t_tick >= -1e-12
    return ExperimentRun(
        case=case.name,
        preload_method=preload,
        axis=case.axis,
        t=t_rec[keep],
        pose_error=(encoders if settings.pose_measurement == "encoders" else actual)[keep],
        actual_error=actual[keep],
        encoder_error=encoders[keep],
        leg_forces=rec_force[keep],
        wrench=rec_wrench[keep],
        t_measured=t_meas[kept_meas],
        measured=measured[kept_meas],
        t_tick=t_tick[kept_tick],
        preload_desired=preload_desired[kept_tick],
        preload=preload_actual[kept_tick],
        sign_changes=sign_changes.copy(),
        contact_openings=openings.copy(),
        min_abs_leg_force=float(min_abs[0]),
        threshold=limits.threshold,
    )


DYNAMICS_STRIDE = 10
"""Ticks between evaluations of :math:`M_{red}` and :math:`h` (module docstring)."""


def _dynamics_along(
    dynamics: ReducedDynamics, poses: np.ndarray, twists: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """:meth:`ReducedDynamics.along` every :data:`DYNAMICS_STRIDE` ticks and at the last,
    linear in between."""
    n = len(poses)
    at = np.unique(np.r_[np.arange(0, n, DYNAMICS_STRIDE), n - 1])
    mass, bias = dynamics.along(poses[at], twists[at])
    k = np.arange(n)
    right = np.minimum(np.searchsorted(at, k, side="right"), len(at) - 1)
    left = np.maximum(right - 1, 0)
    span = np.maximum(at[right] - at[left], 1)
    w = np.clip((k - at[left]) / span, 0.0, 1.0)
    mass_k = (1.0 - w)[:, None, None] * mass[left] + w[:, None, None] * mass[right]
    bias_k = (1.0 - w)[:, None] * bias[left] + w[:, None] * bias[right]
    return mass_k, bias_k


def _equilibrium(
    h: np.ndarray,
    J: np.ndarray,
    preload: float,
    lengths: np.ndarray,
    params: np.ndarray,
    leg: BallscrewParams,
    rng: np.random.Generator,
) -> _Start:
    """Rest at home: leg forces from ``J_6^T f = h - J_7^T f_7`` (the specimen is unloaded
    there), each nut pressed into its flank by the penetration that carries ``f``, the inner
    integrators holding the screw torque ``L f``. The encoders are zeroed there, each
    reading a random fraction of a count from its next edge (where a count's edges fall at
    power-up is chance), and each rotor starts at a random phase of its torque ripple."""
    forces = np.linalg.solve(J[:6].T, h - J[6] * preload)
    if np.any(forces == 0.0):
        raise InputError("leg forces at home", forces.tolist(), "a leg is unloaded at rest")
    legs = np.empty((5, 6))
    legs[L_OFFSET] = lengths + leg.compression(forces) + np.sign(forces) * 0.5 * leg.backlash
    legs[L_ZERO] = lengths
    legs[L_LINEAR_PHASE] = rng.uniform(0.0, 1.0, 6)
    legs[L_MOTOR_PHASE] = rng.uniform(0.0, 1.0, 6)
    legs[L_RIPPLE_PHASE] = rng.uniform(0.0, 2.0 * np.pi, 6)
    s = np.zeros(STATE_SIZE)
    s[INNER_I : INNER_I + 6] = leg.lead * forces / params[P_KIV]
    return _Start(state=s, legs=legs, forces=forces, preload=preload)


def stiffest_mode(
    M: np.ndarray, J6: np.ndarray, leg: BallscrewParams, specimen: np.ndarray
) -> tuple[float, str]:
    """The fastest natural frequency (rad/s) of the plant in contact, and what it is: the
    platform on its six legs and the specimen, or a rotor on its screw's compliance."""
    K = leg.stiffness * J6.T @ J6 + np.diag(specimen)
    platform = float(np.sqrt(np.max(np.linalg.eigvals(np.linalg.solve(M, K)).real)))
    rotor = math.sqrt(leg.stiffness * leg.lead**2 / leg.motor_inertia)
    if platform >= rotor:
        return platform, "platform on its legs"
    return rotor, "rotor on the screw compliance"


def _check_time_step(
    M: FloatArray, J6: FloatArray, leg: BallscrewParams, servo: ServoGains, specimen: FloatArray
) -> None:
    # Semi-implicit Euler is stable to omega dt = 2; a quarter of that keeps the stiffest
    # mode's frequency within 1 %.
    omega, what = stiffest_mode(M, J6, leg, specimen)
    if omega * servo.plant_step > 0.5:
        raise InputError(
            "plant step (1 / (rate * substeps))",
            servo.plant_step,
            f"too coarse for the stiffest mode ({what}, {omega / (2 * np.pi):.0f} Hz): "
            f"need <= {0.5 / omega:.3g} s",
        )


def _check_servo(
    start: _Start,
    params: FloatArray,
    J: FloatArray,
    lengths: FloatArray,
    M: FloatArray,
    h: FloatArray,
    env: StiffEnvironment,
    damping: FloatArray,
    plant: Platform,
) -> None:
    """Refuse servo gains whose closed loop, linearised about the rest state in contact,
    has a pole on or outside the unit circle; the linear map is the kernel's own control
    period, read off by differences. Coulomb friction (it only dissipates), the encoders'
    counts and the torque ripple (bounded disturbances on the linear loop) are off."""
    p = params.copy()
    p[[P_COULOMB, P_MOTOR_COUNT, P_LINEAR_COUNT, P_RIPPLE, P_LINEAR_NOISE]] = 0.0
    held = HeldTick(
        inv_mass=np.linalg.inv(M),
        bias=h,
        jacobian=np.ascontiguousarray(J[:6]),
        lengths=lengths.copy(),
        redundant_row=J[6].copy(),
        spec_wrench=np.zeros(6),
        spec_stiffness=env.stiffness,
        spec_damping=damping,
        arm=plant.interaction_point.copy(),
    )
    vec = held_vector(held)
    rates = np.zeros(6)

    def sample(state: FloatArray) -> FloatArray:
        out = state.copy()
        control_sample(
            out,
            p,
            start.legs,
            lengths,
            rates,
            start.preload,
            vec,
            held.inv_mass,
            held.jacobian,
            held.lengths,
        )
        return out

    n = STATE_SIZE - 12  # the held torque and the reading are outputs of a sample: no state
    A = np.empty((n, n))
    # Small enough to keep every leg in contact, large enough to stay above rounding.
    eps = 1e-7
    for j in range(n):
        up, down = start.state.copy(), start.state.copy()
        up[j] += eps
        down[j] -= eps
        A[:, j] = (sample(up) - sample(down))[:n] / (2 * eps)
    radius = float(np.max(np.abs(np.linalg.eigvals(A))))
    if not radius < 1.0:
        gains = tuple(float(v) for v in params[P_KPO : P_KPO + 4])
        raise InputError(
            "servo gains (position kp, ki, velocity kp, ki)",
            gains,
            f"closed loop unstable at {1.0 / params[P_PERIOD]:g} Hz: pole |z| = {radius:.6f} >= 1",
        )
