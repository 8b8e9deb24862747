"""Redundant-leg plant: the three-mass model of Eqs. 19-21 and its Table 5 / 6 parameters.

The three masses are the motor rotor (angle ``theta``), the ballscrew piston bolted to the
mass-spring-damper (MSD) cylinder (``x_b``) and the MSD piston (``x_s``). The screw is a
rigid constraint, ``x_b = L_s theta`` (the paper's first assumption), so rotor and piston
are one degree of freedom; the MSD piston is fixed to the platform, so ``x_s`` is imposed
(the redundant leg's length change, with its rate and acceleration). Eliminating the screw
force ``f_b`` between Eq. 19 (rotor) and Eq. 20 (piston) with ``theta = x_b / L_s`` gives

.. math::

    M_{eq} \\ddot x_b + B_{eq} \\dot x_b + k (x_b - x_s) + c (\\dot x_b - \\dot x_s)
        = K_{tf} \\tau_m + M_b g_s,
    \\quad M_{eq} = M_b + K_{tf} J_m / L_s,
    \\quad B_{eq} = B_b + K_{tf} B_m / L_s,

and Eq. 21 gives the preload on the platform (compression positive)

.. math::

    f_7 = k (x_b - x_s) + c (\\dot x_b - \\dot x_s) - m_s \\ddot x_s + m_s g_s.

``g_s = g . s_7`` is gravity along the leg's extension direction (from base joint to
platform joint); the paper's ``g_axial`` of Eq. 21 is ``-g_s``. Eq. 20 as printed omits the
ballscrew piston's own weight ``M_b g_s``; it is kept here because the inner position loop
has to carry it.

Efficiency: an ideal screw has ``K_tf = 1 / L_s`` (2475 N/(N m) for Table 5's lead) where
Table 5 gives 2215, so ``eta = K_tf L_s = 0.895``. Eq. 19 applies that ratio to every
torque the screw transmits, including the rotor's inertial and viscous torques, hence the
``eta`` inside ``M_eq`` and ``B_eq`` (``K_tf J_m / L_s = eta J_m / L_s^2``). This
constant-ratio model is what Eqs. 19-20 say; it conserves
``1/2 M_eq xdot_b^2 + 1/2 k (x_b - x_s)^2`` rather than the rotor's true kinetic energy,
which it does only for ``eta = 1``.

The model is linear, so the fixed-step simulation is the exact zero-order-hold
discretisation ``z[k+1] = A_d z[k] + B_d u[k]``, computed once by a matrix exponential, on
the state ``z = (x_b, xdot_b, x_s, xdot_s)`` with inputs ``u = (tau_m, xddot_s, g_s)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np
from numba import njit

from stewart_apc.arrays import FloatArray
from stewart_apc.errors import InputError
from stewart_apc.model.description import Platform
from stewart_apc.model.kinematics import leg_geometry

STANDARD_GRAVITY = 9.80665


@dataclass(frozen=True)
class RedundantLegParams:
    """Redundant leg and its force control (Table 5, Table 6), in SI units.

    Table 5 lost most of its units; each one is resolved below, with the reason.

    Plant (Eqs. 19-21):

    - ``lead`` ``L_s`` (m/rad): 0.404 mm/rad, legible; 2.54 mm per revolution.
    - ``torque_to_force`` ``K_tf`` (N/(N m)): 2215, legible; efficiency 0.895 (see module).
    - ``motor_inertia`` ``J_m`` (kg m^2): 1e-4, the order of an Aerotech BM250 rotor.
    - ``motor_damping`` ``B_m`` (N m s/rad): 0.005. Same unit as the derivative gain
      (0.004), which it rivals in the inner loop: together they damp the position loop to
      about 0.45 of critical, where either alone would leave it near 0.25.
    - ``piston_damping`` ``B_b`` (N s/m): 5. The actuator rows of Table 5 come from the
      motor and actuator manuals, which are in SI; 5 N s/m is a light viscous drag next to
      the rotor's reflected 27 kN s/m, and 5 N s/mm would still be only a fifth of it, so
      the choice barely moves the force tracking.
    - ``piston_mass`` ``M_b`` (kg), ``msd_piston_mass`` ``m_s`` (kg): 2 and 1, legible;
      ``m_s`` may be zero, the ideal the paper names, as it only enters Eq. 21.
    - ``msd_stiffness`` ``k`` (N/m): 100 N/mm. Fixed by the text: the 0.05 mm actuator
      backlash "can only result in 5 N disturbance with the selected spring stiffness".
    - ``msd_damping`` ``c`` (N s/m): 5 N s/mm. The MSD rows were chosen per millimetre like
      the stiffness, and the text's trade-off (too little ``c`` destabilises, too much
      slows the loop) needs ``c / k`` (here 50 ms) comparable to the 10 ms force-loop
      period; 5 N s/m would put it at 50 us and make ``c`` irrelevant. The experiment's
      shock absorber (30 N/mm, 8 N s/mm) has the same proportion.
    - ``gravity_along_leg`` ``g_s = g . s_7`` (m/s^2): the presets use the inner-space leg
      at home, vertical and pushing up, ``g_s = -g``.

    Inner position loop, on the motor angle (continuous-time equivalents, as the paper
    states them):

    - ``position_kp`` (N m/rad) 1.2, ``position_ki`` (N m/(rad s)) 2.4, ``position_kd``
      (N m s/rad) 0.004: with the reflected inertia ``J_m + M_b L_s^2 / eta`` of 1e-4 kg m^2
      this is a 17 Hz loop damped by ``B_m`` and ``Kd``, ten times faster than the force
      loop (-3 dB near 1.5 Hz).
    - ``derivative_filter`` (s): not in the table; 1 ms, a first-order roll-off at 160 Hz,
      ten times above the position loop.
    - ``torque_limit`` (N m): not in the table; 2.0, enough to hold the redundant actuator
      payload limit ``f_7max = 4000 N`` (Table 4) through ``K_tf`` with 10 % to spare.

    Force loop (Eq. 22):

    - ``force_gain`` ``K_i`` (1/s) 10 and ``force_filter`` ``tau`` (s) 0.01, legible. With
      ``k_hat = k`` the loop is ``K_i / (tau s^2 + s + K_i)``; its ramp error is
      ``slope / K_i``, so the steepest preload slope of the x-shear case (about
      350-450 N/s) predicts the reported maximum error of about 45 N.
    - ``stiffness_estimate`` ``k_hat`` (N/m): the presets use the true ``k``.
    - ``preload_limits`` (N): the force loop never commands a spring compression outside
      ``[lo, hi] / k_hat``; Table 4's ``f_7max = 4000 N`` either way for Table 5, Table 6's
      150-1000 N linear range of the shock absorber.
    """

    lead: float
    torque_to_force: float
    motor_inertia: float
    motor_damping: float
    piston_damping: float
    piston_mass: float
    msd_piston_mass: float
    msd_damping: float
    msd_stiffness: float
    gravity_along_leg: float
    position_kp: float
    position_ki: float
    position_kd: float
    derivative_filter: float
    torque_limit: float
    force_gain: float
    force_filter: float
    stiffness_estimate: float
    preload_limits: tuple[float, float]

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            values = value if f.name == "preload_limits" else (value,)
            if not all(isinstance(v, int | float) and math.isfinite(v) for v in values):
                raise InputError(f.name, value, "must be a finite number")
        positive = (
            "lead",
            "torque_to_force",
            "motor_inertia",
            "piston_mass",
            "msd_stiffness",
            "position_kp",
            "derivative_filter",
            "torque_limit",
            "force_gain",
            "force_filter",
            "stiffness_estimate",
        )
        for name in positive:
            if getattr(self, name) <= 0.0:
                raise InputError(name, getattr(self, name), "must be positive")
        for name in (
            "motor_damping",
            "piston_damping",
            "msd_damping",
            "msd_piston_mass",
            "position_ki",
            "position_kd",
        ):
            if getattr(self, name) < 0.0:
                raise InputError(name, getattr(self, name), "must not be negative")
        if self.efficiency > 1.0 + 1e-12:
            raise InputError(
                "torque_to_force",
                self.torque_to_force,
                f"exceeds the ideal screw's 1 / lead = {1.0 / self.lead:.1f} N/(N m): "
                f"efficiency {self.efficiency:.3f} > 1",
            )
        lo, hi = self.preload_limits
        if not lo < hi:
            raise InputError("preload_limits", self.preload_limits, "need lower < upper")

    @property
    def efficiency(self) -> float:
        """``eta = K_tf L_s``: the screw's force over the ideal screw's."""
        return self.torque_to_force * self.lead

    @property
    def equivalent_mass(self) -> float:
        """``M_eq = M_b + K_tf J_m / L_s`` (kg), rotor and piston as one mass at ``x_b``."""
        return self.piston_mass + self.torque_to_force * self.motor_inertia / self.lead

    @property
    def equivalent_damping(self) -> float:
        """``B_eq = B_b + K_tf B_m / L_s`` (N s/m), rotor and piston friction at ``x_b``."""
        return self.piston_damping + self.torque_to_force * self.motor_damping / self.lead


#: :implements: Table 5
TABLE_5 = RedundantLegParams(
    lead=0.404e-3,
    torque_to_force=2215.0,
    motor_inertia=1e-4,
    motor_damping=0.005,
    piston_damping=5.0,
    piston_mass=2.0,
    msd_piston_mass=1.0,
    msd_damping=5e3,
    msd_stiffness=100e3,
    gravity_along_leg=-STANDARD_GRAVITY,
    position_kp=1.2,
    position_ki=2.4,
    position_kd=0.004,
    derivative_filter=1e-3,
    torque_limit=2.0,
    force_gain=10.0,
    force_filter=0.01,
    stiffness_estimate=100e3,
    preload_limits=(-4000.0, 4000.0),
)
"""Force-control simulation (Table 5, Section 4.3)."""

#: :implements: Table 6
TABLE_6 = replace(
    TABLE_5,
    msd_stiffness=30e3,
    msd_damping=8e3,
    force_gain=2.0,
    force_filter=0.016,
    stiffness_estimate=30e3,
    preload_limits=(150.0, 1000.0),
)
"""Experiment (Table 6, Section 5): the shock absorber (30 N/mm, 8 N s/mm from Section 5's
static test) and its linear range; ``K_i`` keeps Table 5's 1/s. Everything else as Table 5,
as the table's caption says."""

RIG_TABLE_5 = replace(TABLE_5, force_filter=0.04)
"""Table 5 for the runtime's loop (docs/loop-analysis.md): the EPOS2 takes velocity
commands through a driver cycle (two driver periods of delay at worst, 20 ms at 100 Hz), and
the position loop's feed-forward of Eq. 22's rate drives the MSD damper directly, a path
whose gain ``K_i c / k_hat`` (0.5 here) only Eq. 22's low-pass rolls off. With Table 5's
``tau = 10 ms`` no position gain gives 6 dB of gain margin at twice that delay; 40 ms does
(with a position gain of 1/s: 55 deg, 7.6 dB), keeping ``K_i`` and so the ramp error
``slope / K_i``. The paper's simulations keep :data:`TABLE_5`."""


def redundant_leg_matrices(params: RedundantLegParams) -> tuple[FloatArray, FloatArray]:
    """Continuous ``(A, B)`` of the reduced Eqs. 19-20: ``zdot = A z + B u`` with
    ``z = (x_b, xdot_b, x_s, xdot_s)`` and ``u = (tau_m, xddot_s, g_s)``.

    :implements: Eqs. 19, 20
    """
    m = params.equivalent_mass
    k, c = params.msd_stiffness, params.msd_damping
    a = np.zeros((4, 4))
    a[0, 1] = 1.0
    a[1] = (-k / m, -(params.equivalent_damping + c) / m, k / m, c / m)
    a[2, 3] = 1.0
    b = np.zeros((4, 3))
    b[1, 0] = params.torque_to_force / m
    b[1, 2] = params.piston_mass / m
    b[3, 1] = 1.0
    return a, b


def redundant_leg_preload(
    params: RedundantLegParams,
    x_b: float,
    x_b_dot: float,
    x_s: float,
    x_s_dot: float,
    x_s_ddot: float,
) -> float:
    """Eq. 21: the preload ``f_7`` (N, compression positive) the leg puts on the platform.

    :implements: Eq. 21
    """
    return (
        params.msd_stiffness * (x_b - x_s)
        + params.msd_damping * (x_b_dot - x_s_dot)
        + params.msd_piston_mass * (params.gravity_along_leg - x_s_ddot)
    )


def fastest_rate(params: RedundantLegParams) -> float:
    """Largest ``|lambda|`` (1/s) of the plant's own modes (motor torque held)."""
    return float(np.max(np.abs(np.linalg.eigvals(redundant_leg_matrices(params)[0][:2, :2]))))


class RedundantLegPlant:
    """Fixed-step simulation of the redundant leg, exact for inputs held over a step.

    ``impose`` sets the platform's motion of the MSD piston (length change, rate,
    acceleration; the acceleration is then held), ``step`` advances one ``dt`` under a held
    motor torque. State is kept as floats because the loop runs thousands of steps per
    simulated second.
    """

    __slots__ = (
        "_a_s",
        "_ad",
        "_bias",
        "_half_dt2",
        "_u",
        "ad",
        "bd",
        "dt",
        "params",
        "v_b",
        "v_s",
        "x_b",
        "x_s",
    )

    def __init__(self, params: RedundantLegParams, dt: float):
        if not (isinstance(dt, int | float) and math.isfinite(dt) and dt > 0.0):
            raise InputError("dt", dt, "must be a positive finite time step (s)")
        rate = fastest_rate(params)
        # The torque and the piston acceleration are held over a step; past half the
        # fastest time constant the hold no longer resembles the signals it samples.
        if dt * rate > 0.5:
            raise InputError(
                "dt",
                dt,
                f"too coarse for the fastest plant mode ({rate:.4g} 1/s): need dt <= "
                f"{0.5 / rate:.3g} s",
            )
        self.params = params
        self.dt = float(dt)
        # scipy.linalg is imported here, not with the module: the runtime imports these
        # parameters at its start, and only the simulated plant needs the exponential.
        from scipy.linalg import expm

        a, b = redundant_leg_matrices(params)
        block = np.zeros((7, 7))
        block[:4, :4] = a * dt
        block[:4, 4:] = b * dt
        zoh = expm(block)
        self.ad = zoh[:4, :4]
        self.bd = zoh[:4, 4:]
        self.ad.flags.writeable = False
        self.bd.flags.writeable = False
        a0, a1 = self.ad[0].tolist(), self.ad[1].tolist()
        self._ad = (a0[0], a0[1], a0[2], a0[3], a1[0], a1[1], a1[2], a1[3])
        self._u = (float(self.bd[0, 0]), float(self.bd[1, 0]))
        self._half_dt2 = 0.5 * dt * dt
        self.x_b = self.v_b = self.x_s = self.v_s = 0.0
        self.impose(0.0, 0.0, 0.0)

    def impose(self, x_s: float, x_s_dot: float, x_s_ddot: float) -> None:
        """Set the MSD piston's motion from the platform; the acceleration is then held."""
        self.x_s, self.v_s, self._a_s = x_s, x_s_dot, x_s_ddot
        bd, g = self.bd, self.params.gravity_along_leg
        self._bias = (
            float(bd[0, 1] * x_s_ddot + bd[0, 2] * g),
            float(bd[1, 1] * x_s_ddot + bd[1, 2] * g),
        )

    def step(self, torque: float) -> None:
        """Advance ``dt`` with the motor torque ``tau_m`` (N m) held."""
        self.x_b, self.v_b, self.x_s, self.v_s = plant_sample(
            self._ad,
            self._u,
            self._bias,
            self.dt,
            self._half_dt2,
            self.x_b,
            self.v_b,
            self.x_s,
            self.v_s,
            self._a_s,
            torque,
        )

    @property
    def step_matrix(self) -> tuple[float, float, float, float, float, float, float, float]:
        """The first two rows of the step's state matrix (the ballscrew's position and
        rate from the four states), as :func:`plant_sample` takes them."""
        return self._ad

    @property
    def step_input(self) -> tuple[float, float]:
        """The torque's column of the step, first two rows."""
        return self._u

    @property
    def step_bias(self) -> tuple[float, float]:
        """What the held MSD acceleration and gravity add over a step, first two rows."""
        return self._bias

    @property
    def steps(self) -> tuple[float, float]:
        """``(dt, dt^2 / 2)``."""
        return self.dt, self._half_dt2

    @property
    def held_acceleration(self) -> float:
        """The MSD piston's acceleration held since :meth:`impose`."""
        return self._a_s

    @property
    def angle(self) -> float:
        """Motor encoder angle ``theta = x_b / L_s`` (rad)."""
        return self.x_b / self.params.lead

    @property
    def preload(self) -> float:
        """Eq. 21 at the current state (N)."""
        return redundant_leg_preload(self.params, self.x_b, self.v_b, self.x_s, self.v_s, self._a_s)


@njit(cache=True, inline="always")
def plant_sample(
    ad: tuple[float, float, float, float, float, float, float, float],
    u: tuple[float, float],
    bias: tuple[float, float],
    dt: float,
    half_dt2: float,
    x_b: float,
    v_b: float,
    x_s: float,
    v_s: float,
    a_s: float,
    torque: float,
) -> tuple[float, float, float, float]:
    """:meth:`RedundantLegPlant.step` on its state: ``(x_b, v_b, x_s, v_s)`` after ``dt``
    under ``torque``."""
    a00, a01, a02, a03, a10, a11, a12, a13 = ad
    x_b, v_b = (
        a00 * x_b + a01 * v_b + a02 * x_s + a03 * v_s + u[0] * torque + bias[0],
        a10 * x_b + a11 * v_b + a12 * x_s + a13 * v_s + u[1] * torque + bias[1],
    )
    # The imposed piston is a double integrator of its held acceleration: exact.
    return x_b, v_b, x_s + dt * v_s + half_dt2 * a_s, v_s + dt * a_s


def leg_parameters(platform: Platform, params: RedundantLegParams = TABLE_5) -> RedundantLegParams:
    """``params`` with gravity along the platform's redundant leg at home (``g . s_7``)."""
    s7 = leg_geometry(platform, platform.home).units[0, 6]
    return replace(params, gravity_along_leg=float(platform.gravity @ s7))
