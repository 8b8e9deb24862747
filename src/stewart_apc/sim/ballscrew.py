r"""Six ballscrew legs with backlash under dual-loop PID, and the platform they carry: the
compiled 10 kHz kernel of the experiment simulation (Section 5).

Each leg ``i`` is a motor (angle :math:`\theta_i`) turning a screw of lead :math:`L` whose
nut, at :math:`n_i = L\theta_i + n_{0,i}` in leg-length coordinates, drives the piston, whose
position is the leg length :math:`l_i` (the piston is pinned to the platform). Between nut
and piston sit a backlash gap :math:`g` and the axial compliance :math:`k_s, c_s` of
screw, nut and bearings. With :math:`\delta_i = n_i - l_i`,

.. math::

    f_i = \begin{cases}
      \max(0,\; k_s(\delta_i - g/2) + c_s\dot\delta_i) & \delta_i > g/2 \\
      0 & |\delta_i| \le g/2 \\
      \min(0,\; k_s(\delta_i + g/2) + c_s\dot\delta_i) & \delta_i < -g/2
    \end{cases}

(compression positive: the nut pushes the piston out). The contact only pushes, so the
damper never pulls the flanks together. With a Hertzian reference load :math:`F_h > 0` the
spring term :math:`k_s x` (:math:`x` the flank's penetration past the gap) becomes the
ball contact's :math:`K_h x^{3/2}`, whose stiffness :math:`\tfrac32 K_h x^{1/2}
= \tfrac32 K_h^{2/3} F^{1/3}` equals :math:`k_s` at :math:`F = F_h`:

.. math:: K_h = \left(\frac{k_s}{1.5\,F_h^{1/3}}\right)^{3/2} .

The motor:

.. math::

    J_m \ddot\theta_i = \tau_i + \tau_r \sin(N_r\theta_i + \varphi_i) - B_m \dot\theta_i
      - \tau_c\,\mathrm{sgn}(\dot\theta_i) - L f_i

with a torque ripple (cogging plus commutation ripple) of amplitude :math:`\tau_r` and
:math:`N_r` cycles per revolution (evaluated at each control sample and held with the
command: at the protocol's speeds its phase moves by under 0.01 rad per control period),
and Coulomb friction as a set-valued law (the rotor sticks when the step's friction impulse
can stop it), so it holds still without a regularising slope. The platform:

.. math:: M_{red}\,\dot V = J^T f + J_7^T f_7 + W_{spec} - h ,

with ``V = (v, omega)`` of o in O, :math:`M_{red}`, :math:`h` (Coriolis and gravity) and the
Jacobians held over a 100 Hz tick, and the pose integrated as a small world-frame increment
``dx = (dt, dphi)`` from the tick's anchor pose, leg lengths to first order,
:math:`l = l_a + J\,dx`; :func:`reanchor` folds ``dx`` into the anchor at each tick's start
and evaluates the anchor's legs and specimen exactly. The specimen is a spring-damper about
the interaction point ``r``:
:math:`F = F_a - K_t(dt + d\phi\times r) - C_t(v + \omega\times r)`,
:math:`M = M_a - K_r d\phi - C_r\omega`, moved to o as :math:`M + r \times F`.

Control, per leg, every control period ``T`` (10 kHz), kinematics-based as on the rig: the
outer loop on the linear encoder (the piston) gives a nut velocity reference from the
desired length :math:`l_d` (inverse kinematics at 1 kHz) and its rate,
:math:`v_r = \dot l_d + K_{po} e + K_{io}\int e`, :math:`e = l_d - \hat l`; the inner loop on
the motor encoder is a PI on the rotor speed (backward difference of the encoder angle),
:math:`\tau = K_{pv} e_\omega + K_{iv}\int e_\omega`, :math:`e_\omega = v_r/L - \hat\omega`,
saturated at the torque limit with conditional integration. Both encoders count: with a
count :math:`q` and a phase :math:`\phi \in [0, 1)` (where the reading sits within a count
at power-up), :math:`\hat l = l_0 + q_l\lfloor (l - l_0)/q_l + \phi_l\rfloor` about the
length :math:`l_0` the encoder was zeroed at, and
:math:`\hat\theta = q_m\lfloor\theta/q_m + \phi_m\rfloor`; a zero count is an ideal
encoder. The linear encoders' readings carry white noise of RMS :math:`\sigma_l` per sample
before the count (:math:`l \to l + \sigma_l n`, :math:`n \sim N(0, 1)` from the compiled
code's own generator, :func:`seed_kernel`), and the kernel keeps each leg's last
:math:`l_d - \hat l` (the ``READING`` block) for the forward kinematics of the readings.
The torque is held over the ``substeps`` plant steps of a control period (semi-implicit
Euler).

The kernel is compiled with floating-point reassociation and contraction (:data:`FAST`) and
numpy's error model (no zero-division checks); the runs are chaotic in their last digits,
so results are repeatable on one machine, and agree across machines statistically.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numba import njit

from stewart_apc.arrays import BoolArray, FloatArray, IntArray
from stewart_apc.errors import InputError

# Floating-point reassociation and fused multiply-adds; no assumptions about NaN or inf
# (the smallest-force tracker starts at inf).
FAST = {"reassoc", "contract", "nsz", "arcp"}

# Layout of the flat state vector: motor angle and rate, outer and inner integrals, the
# encoder angle of the previous sample, the pose increment and the twist, the held torque,
# the linear encoders' last error (l_d - reading); the last two are outputs of a sample.
THETA, OMEGA, OUTER_I, INNER_I, THETA_PREV, DX, TWIST, TORQUE, READING = (6 * k for k in range(9))
STATE_SIZE = 54

# Layout of the packed parameter vector the kernel reads.
(
    P_LEAD,
    P_INERTIA,
    P_DAMPING,
    P_COULOMB,
    P_HALF_GAP,
    P_STIFFNESS,
    P_CONTACT_DAMPING,
    P_TORQUE_LIMIT,
    P_HERTZ,
    P_MOTOR_COUNT,
    P_LINEAR_COUNT,
    P_RIPPLE,
    P_RIPPLE_ORDER,
    P_KPO,
    P_KIO,
    P_KPV,
    P_KIV,
    P_PERIOD,
    P_SUBSTEPS,
    P_LINEAR_NOISE,
) = range(20)

# Rows of the per-leg constants the kernel reads: the nut's offset (m), the length the linear
# encoder was zeroed at (m), the phases of the linear and motor encoders within a count, and
# the ripple's phase (rad).
L_OFFSET, L_ZERO, L_LINEAR_PHASE, L_MOTOR_PHASE, L_RIPPLE_PHASE = range(5)


@dataclass(frozen=True)
class BallscrewParams:
    """One position-controlled leg (SI), an EDRIVE VT209-07 ballscrew on an Aerotech BM250.

    - ``lead`` (m/rad): 0.404 mm/rad (2.54 mm/rev), the VT209-07 lead of Table 5.
    - ``motor_inertia`` (kg m^2): 1e-4, rotor plus screw, as Table 5.
    - ``motor_damping`` (N m s/rad): 0.005, as Table 5.
    - ``coulomb_torque`` (N m): 0.01, screw, nut and seal drag; 25 N at the nut.
    - ``backlash`` (m): 0.05 mm, the paper's figure, the full gap between the flanks.
    - ``stiffness`` (N/m): 50 N/um, screw, nut and bearings in series; with a Hertzian
      contact, the stiffness at ``hertz_load``.
    - ``hertz_load`` (N): 1.5 kN, where the ball contact's stiffness is ``stiffness``
      (ballscrew catalogues quote the nut's stiffness near a third of the dynamic load
      rating; Table 4's 4 kN leg limit stands for the rating). Below it the contact softens
      as ``F^(1/3)``: 19 N/um at 80 N, 9 N/um at 10 N. 0 is the linear contact.
    - ``damping`` (N s/m): 2 kN s/m, about 4 % of critical on the platform's modes.
    - ``torque_limit`` (N m): 2, the amplifier's peak current through the motor constant.
    - ``motor_counts`` (per rev): 4000, the BM250's 1000-line encoder decoded x4 by the
      FPGA: 1.571 mrad, 0.635 um at the nut. 0 is an ideal encoder.
    - ``linear_resolution`` (m): 0.5 um, a 20 um-pitch optical scale interpolated x40 (the
      coarse end of the 0.1-0.5 um such readheads offer; the paper does not name the
      rig's). 0 is an ideal encoder.
    - ``ripple_torque`` (N m) 0.01 at ``ripple_cycles`` 24 per rev: cogging and commutation
      ripple of a slotted brushless servo, about 1 % of a BM250's 1 N m continuous torque,
      at the sixth electrical harmonic of an 8-pole rotor (also the cogging order of a
      24-slot stator); 25 N at the nut.
    - ``linear_noise`` (m): 0, RMS white noise on each linear encoder reading per control
      sample (interpolation jitter and pick-up on the scale's analogue signals); the
      calibration (:mod:`stewart_apc.sim.calibration`) identifies the rig's.
    """

    lead: float = 0.404e-3
    motor_inertia: float = 1e-4
    motor_damping: float = 0.005
    coulomb_torque: float = 0.01
    backlash: float = 0.05e-3
    stiffness: float = 50e6
    hertz_load: float = 1500.0
    damping: float = 2e3
    torque_limit: float = 2.0
    motor_counts: float = 4000.0
    linear_resolution: float = 0.5e-6
    ripple_torque: float = 0.01
    ripple_cycles: float = 24.0
    linear_noise: float = 0.0

    def __post_init__(self) -> None:
        _check_fields(
            self,
            positive=("lead", "motor_inertia", "stiffness", "torque_limit"),
        )

    @property
    def hertz_constant(self) -> float:
        """:math:`K_h` (N/m^1.5) of the module docstring; 0 for the linear contact."""
        if self.hertz_load == 0.0:
            return 0.0
        k_h: float = (self.stiffness / (1.5 * self.hertz_load ** (1.0 / 3.0))) ** 1.5
        return k_h

    def compression(self, force: FloatArray) -> FloatArray:
        """The flank penetration (m) past the gap that carries ``force`` (N) at rest, signed
        as the force."""
        f = np.abs(np.asarray(force, dtype=float))
        k_h = self.hertz_constant
        x = f / self.stiffness if k_h == 0.0 else (f / k_h) ** (2.0 / 3.0)
        signed: FloatArray = np.sign(force) * x
        return signed


@dataclass(frozen=True)
class ServoGains:
    """The dual-loop PID of each leg, run at ``rate`` (Hz) with ``substeps`` plant steps per
    control period.

    - ``position_kp`` (1/s) 50 and ``position_ki`` (1/s^2) 400: the outer loop on the
      linear encoder, an 8 Hz loop (``omega_n = 20`` 1/s, damping 1.25) well under the
      inner loop. Near 20 Hz (120 1/s) it pumps the platform's rattle between the gaps
      (about 105 Hz) into a limit cycle of kilonewtons on all six legs as soon as one leg
      loses contact, where the rig showed micrometres.
    - ``velocity_kp`` (N m s/rad) 0.1 and ``velocity_ki`` (N m/rad) 20: the inner loop on
      the rotor speed, about 70 Hz, damped by its own ``kp``.
    - ``rate`` 10 kHz, the FPGA loop of Section 5; ``substeps`` 2, so the plant step
      (50 us) resolves the platform's stiffest mode on its legs (about 420 Hz) with margin.
    """

    position_kp: float = 50.0
    position_ki: float = 400.0
    velocity_kp: float = 0.1
    velocity_ki: float = 20.0
    rate: float = 10_000.0
    substeps: int = 2

    def __post_init__(self) -> None:
        _check_fields(self, positive=("position_kp", "velocity_kp", "velocity_ki", "rate"))
        if not (isinstance(self.substeps, int) and self.substeps >= 1):
            raise InputError("substeps", self.substeps, "must be a positive integer")

    @property
    def period(self) -> float:
        return 1.0 / self.rate

    @property
    def plant_step(self) -> float:
        return 1.0 / (self.rate * self.substeps)


def _check_fields(value: BallscrewParams | ServoGains, positive: tuple[str, ...]) -> None:
    for f in fields(value):
        v = getattr(value, f.name)
        if not (isinstance(v, int | float) and math.isfinite(v)):
            raise InputError(f.name, v, "must be a finite number")
        if f.name in positive and v <= 0.0:
            raise InputError(f.name, v, "must be positive")
        if v < 0.0:
            raise InputError(f.name, v, "must not be negative")


def pack_params(leg: BallscrewParams, gains: ServoGains) -> np.ndarray:
    """The parameter vector the kernel reads (layout ``P_*``)."""
    return np.array(
        [
            leg.lead,
            leg.motor_inertia,
            leg.motor_damping,
            leg.coulomb_torque,
            0.5 * leg.backlash,
            leg.stiffness,
            leg.damping,
            leg.torque_limit,
            leg.hertz_constant,
            2.0 * math.pi / leg.motor_counts if leg.motor_counts > 0.0 else 0.0,
            leg.linear_resolution,
            leg.ripple_torque,
            leg.ripple_cycles,
            gains.position_kp,
            gains.position_ki,
            gains.velocity_kp,
            gains.velocity_ki,
            gains.period,
            float(gains.substeps),
            leg.linear_noise,
        ]
    )


@dataclass(frozen=True)
class HeldTick:
    """What the platform side holds over one tick (all in O, about o).

    ``inv_mass`` (6, 6) :math:`M_{red}^{-1}`; ``bias`` (6,) :math:`h`; ``jacobian`` (6, 6)
    legs 1-6; ``lengths`` (6,) at the anchor; ``redundant_row`` (6,) :math:`J_7`;
    ``spec_wrench`` (6,) the specimen's wrench at ``r`` at the anchor; ``spec_stiffness`` and
    ``spec_damping`` (6,); ``arm`` (3,) :math:`r = R_a r_e`.
    """

    inv_mass: np.ndarray
    bias: np.ndarray
    jacobian: np.ndarray
    lengths: np.ndarray
    redundant_row: np.ndarray
    spec_wrench: np.ndarray
    spec_stiffness: np.ndarray
    spec_damping: np.ndarray
    arm: np.ndarray


@njit(cache=True, fastmath=FAST, error_model="numpy")
def contact_force(
    delta: float, rate: float, half_gap: float, k: float, c: float, k_h: float
) -> float:
    """The nut-piston force of the module docstring: zero in the gap, only pushing; linear
    in the penetration for ``k_h == 0``, Hertzian (``k_h x^1.5``) otherwise."""
    if delta > half_gap:
        x = delta - half_gap
        f = (k * x if k_h == 0.0 else k_h * x * math.sqrt(x)) + c * rate
        return f if f > 0.0 else 0.0
    if delta < -half_gap:
        x = -half_gap - delta
        f = -(k * x if k_h == 0.0 else k_h * x * math.sqrt(x)) + c * rate
        return f if f < 0.0 else 0.0
    return 0.0


@njit(cache=True, fastmath=FAST, error_model="numpy")
def _count(value: float, count: float, phase: float) -> float:
    """An encoder's reading of ``value``: whole counts, ``phase`` of a count off zero."""
    if count == 0.0:
        return value
    return count * math.floor(value / count + phase)


@njit(cache=True, fastmath=FAST, error_model="numpy", inline="always")
def _servo(
    s: FloatArray,
    p: FloatArray,
    legs: FloatArray,
    l_d: FloatArray,
    l_d_rate: FloatArray,
    jacobian: FloatArray,
    lengths: FloatArray,
) -> None:
    """One control sample: both loops of every leg on the encoders' counts; the torque goes
    to ``s[TORQUE:]`` and the motor encoder's reading to ``s[THETA_PREV:]``."""
    lead, period = p[P_LEAD], p[P_PERIOD]
    kpo, kio, kpv, kiv = p[P_KPO], p[P_KIO], p[P_KPV], p[P_KIV]
    limit, q_l, q_m = p[P_TORQUE_LIMIT], p[P_LINEAR_COUNT], p[P_MOTOR_COUNT]
    noise = p[P_LINEAR_NOISE]
    ripple, cycles = p[P_RIPPLE], p[P_RIPPLE_ORDER]
    for i in range(6):
        length = lengths[i] - legs[L_ZERO, i]
        for j in range(6):
            length += jacobian[i, j] * s[DX + j]
        if noise != 0.0:
            length += noise * np.random.standard_normal()  # noqa: NPY002 (numba's generator)
        reading = legs[L_ZERO, i] + _count(length, q_l, legs[L_LINEAR_PHASE, i])
        error = l_d[i] - reading
        s[READING + i] = error
        s[OUTER_I + i] += period * error
        v_ref = l_d_rate[i] + kpo * error + kio * s[OUTER_I + i]
        angle = _count(s[THETA + i], q_m, legs[L_MOTOR_PHASE, i])
        speed = (angle - s[THETA_PREV + i]) / period
        s[THETA_PREV + i] = angle
        e_w = v_ref / lead - speed
        integral = s[INNER_I + i] + period * e_w
        torque = kpv * e_w + kiv * integral
        if -limit <= torque <= limit:
            s[INNER_I + i] = integral
        else:
            if (torque > 0.0) != (e_w > 0.0):
                s[INNER_I + i] = integral
            torque = limit if torque > 0.0 else -limit
        # The ripple's phase moves by under 0.01 rad per control period at the
        # protocol's speeds: it is held with the command.
        if ripple != 0.0:
            torque += ripple * math.sin(cycles * s[THETA + i] + legs[L_RIPPLE_PHASE, i])
        s[TORQUE + i] = torque


@njit(cache=True, fastmath=FAST, error_model="numpy", inline="always")
def _plant_step(
    s: FloatArray,
    p: FloatArray,
    legs: FloatArray,
    dt: float,
    f7: float,
    held_vec: FloatArray,
    inv_mass: FloatArray,
    jacobian: FloatArray,
    lengths: FloatArray,
    scratch: FloatArray,
) -> None:
    """One semi-implicit Euler step of motors and platform. ``scratch`` (18,) receives the
    leg forces (0:6) and the specimen wrench at ``r`` (6:12); 12:18 is the platform load."""
    lead, inertia, damping, coulomb = p[P_LEAD], p[P_INERTIA], p[P_DAMPING], p[P_COULOMB]
    half_gap, k, c, k_h = p[P_HALF_GAP], p[P_STIFFNESS], p[P_CONTACT_DAMPING], p[P_HERTZ]
    # held_vec: bias 0:6, J7 6:12, specimen wrench 12:18, stiffness 18:24, damping 24:30,
    # arm 30:33
    forces = scratch[0:6]
    wrench = scratch[6:12]
    load = scratch[12:18]
    for i in range(6):
        length = lengths[i]
        rate = 0.0
        for j in range(6):
            length += jacobian[i, j] * s[DX + j]
            rate += jacobian[i, j] * s[TWIST + j]
        delta = lead * s[THETA + i] + legs[L_OFFSET, i] - length
        f = contact_force(delta, lead * s[OMEGA + i] - rate, half_gap, k, c, k_h)
        forces[i] = f
    rx, ry, rz = held_vec[30], held_vec[31], held_vec[32]
    dpx, dpy, dpz = s[DX + 3], s[DX + 4], s[DX + 5]
    wx, wy, wz = s[TWIST + 3], s[TWIST + 4], s[TWIST + 5]
    disp = (
        s[DX + 0] + dpy * rz - dpz * ry,
        s[DX + 1] + dpz * rx - dpx * rz,
        s[DX + 2] + dpx * ry - dpy * rx,
    )
    vel = (
        s[TWIST + 0] + wy * rz - wz * ry,
        s[TWIST + 1] + wz * rx - wx * rz,
        s[TWIST + 2] + wx * ry - wy * rx,
    )
    for j in range(3):
        wrench[j] = held_vec[12 + j] - held_vec[18 + j] * disp[j] - held_vec[24 + j] * vel[j]
        wrench[3 + j] = (
            held_vec[15 + j]
            - held_vec[21 + j] * s[DX + 3 + j]
            - held_vec[27 + j] * s[TWIST + 3 + j]
        )
    fx, fy, fz = wrench[0], wrench[1], wrench[2]
    load[0], load[1], load[2] = fx, fy, fz
    load[3] = wrench[3] + ry * fz - rz * fy
    load[4] = wrench[4] + rz * fx - rx * fz
    load[5] = wrench[5] + rx * fy - ry * fx
    for j in range(6):
        total = load[j] + held_vec[6 + j] * f7 - held_vec[j]
        for i in range(6):
            total += jacobian[i, j] * forces[i]
        load[j] = total
    for j in range(6):
        acc = 0.0
        for m in range(6):
            acc += inv_mass[j, m] * load[m]
        s[TWIST + j] += dt * acc
    for j in range(6):
        s[DX + j] += dt * s[TWIST + j]
    impulse = coulomb * dt / inertia
    for i in range(6):
        torque = s[TORQUE + i] - damping * s[OMEGA + i] - lead * forces[i]
        w = s[OMEGA + i] + dt * torque / inertia
        if w > impulse:
            w -= impulse
        elif w < -impulse:
            w += impulse
        else:
            w = 0.0
        s[OMEGA + i] = w
        s[THETA + i] += dt * w


@njit(cache=True)
def control_sample(
    s: FloatArray,
    p: FloatArray,
    legs: FloatArray,
    l_d: FloatArray,
    l_d_rate: FloatArray,
    f7: float,
    held_vec: FloatArray,
    inv_mass: FloatArray,
    jacobian: FloatArray,
    lengths: FloatArray,
) -> None:
    """One control period: servo, then ``substeps`` plant steps (for linearisation)."""
    scratch = np.empty(18)
    _servo(s, p, legs, l_d, l_d_rate, jacobian, lengths)
    n = int(p[P_SUBSTEPS])
    dt = p[P_PERIOD] / n
    for _ in range(n):
        _plant_step(s, p, legs, dt, f7, held_vec, inv_mass, jacobian, lengths, scratch)


@njit(cache=True, fastmath=FAST, error_model="numpy")
def advance_tick(
    s: FloatArray,
    p: FloatArray,
    legs: FloatArray,
    l_d: FloatArray,
    l_d_rate: FloatArray,
    f7_start: float,
    f7_end: float,
    held_vec: FloatArray,
    inv_mass: FloatArray,
    jacobian: FloatArray,
    lengths: FloatArray,
    last_sign: FloatArray,
    sign_changes: IntArray,
    loaded: BoolArray,
    openings: IntArray,
    min_abs: FloatArray,
    rec_dx: FloatArray,
    rec_force: FloatArray,
    rec_wrench: FloatArray,
    rec_reading: FloatArray,
) -> None:
    """One tick: ``len(l_d)`` kinematics samples (1 kHz, desired lengths ``l_d`` and rates
    held; ``legs`` the per-leg constants, rows ``L_*``), each ``samples`` control periods
    of ``substeps`` plant steps. ``f7`` goes linearly from ``f7_start`` to ``f7_end``.
    Counts each leg's sign changes into ``sign_changes`` (``last_sign`` carries the last
    non-zero sign across ticks) and its contact openings, a loaded flank coming free, into
    ``openings`` (``loaded`` carries whether it was in contact), keeps the smallest
    ``|f_i|`` in ``min_abs[0]`` and records ``dx``, leg forces and the specimen wrench at
    the end of each kinematics sample."""
    scratch = np.empty(18)
    forces = scratch[0:6]
    wrench = scratch[6:12]
    n_sub = int(p[P_SUBSTEPS])
    period = p[P_PERIOD]
    dt = period / n_sub
    n_kin = l_d.shape[0]
    samples = int(1e-3 / period + 0.5)
    total = n_kin * samples * n_sub
    step = 0
    for m in range(n_kin):
        for _ in range(samples):
            _servo(s, p, legs, l_d[m], l_d_rate[m], jacobian, lengths)
            for _ in range(n_sub):
                f7 = f7_start + (f7_end - f7_start) * (step + 0.5) / total
                _plant_step(s, p, legs, dt, f7, held_vec, inv_mass, jacobian, lengths, scratch)
                step += 1
                for i in range(6):
                    f = forces[i]
                    if f == 0.0:
                        if loaded[i]:
                            openings[i] += 1
                        loaded[i] = False
                    else:
                        loaded[i] = True
                    if f > 0.0:
                        if last_sign[i] < 0.0:
                            sign_changes[i] += 1
                        last_sign[i] = 1.0
                    elif f < 0.0:
                        if last_sign[i] > 0.0:
                            sign_changes[i] += 1
                        last_sign[i] = -1.0
                    a = abs(f)
                    if a < min_abs[0]:
                        min_abs[0] = a
        for j in range(6):
            rec_dx[m, j] = s[DX + j]
            rec_force[m, j] = forces[j]
            rec_wrench[m, j] = wrench[j]
            rec_reading[m, j] = s[READING + j]


@njit(cache=True)
def seed_kernel(seed: int) -> None:
    """Seed the compiled code's generator (numba keeps one per thread, apart from numpy's):
    the linear encoders' noise."""
    np.random.seed(seed)  # noqa: NPY002


def held_vector(held: HeldTick) -> np.ndarray:
    """The flat held-vector layout ``_plant_step`` reads."""
    return np.concatenate(
        [
            held.bias,
            held.redundant_row,
            held.spec_wrench,
            held.spec_stiffness,
            held.spec_damping,
            held.arm,
        ]
    )


@njit(cache=True)
def reanchor(
    s: FloatArray,
    anchor_t: FloatArray,
    anchor_R: FloatArray,
    base_joints: FloatArray,
    platform_joints: FloatArray,
    r_e: FloatArray,
    home_p: FloatArray,
    R_home: FloatArray,
    held: FloatArray,
    J6: FloatArray,
    lengths: FloatArray,
) -> None:
    r"""Start a tick: fold the pose increment ``dx`` of ``s`` into the anchor
    (:math:`t \mathrel{+}= dt`, :math:`R \leftarrow \mathrm{Rot}(d\phi) R`, Rodrigues) and
    zero it, then write what the tick holds at the new anchor: the legs' lengths and
    Jacobian rows (Eq. 4, :math:`[s_i, R b_i \times s_i]`, as
    :func:`stewart_apc.model.kinematics.leg_geometry`) into ``lengths`` (6 + m,) and ``J6``
    (legs 1-6) with the redundant row in ``held[6:12]``, and the specimen's wrench at
    ``r = R r_e`` (``held[12:18]``, the stiffness in ``held[18:24]``; as
    :meth:`stewart_apc.model.environment.StiffEnvironment.wrench`) with the arm ``r``
    (``held[30:33]``). ``home_p`` is the interaction point's home position in O."""
    px, py, pz = s[DX + 3], s[DX + 4], s[DX + 5]
    angle = math.sqrt(px * px + py * py + pz * pz)
    if angle < 1e-12:
        a, b = 1.0, 0.5
    else:
        a, b = math.sin(angle) / angle, (1.0 - math.cos(angle)) / (angle * angle)
    K = np.array([[0.0, -pz, py], [pz, 0.0, -px], [-py, px, 0.0]])
    rot = np.eye(3) + a * K + b * (K @ K)
    anchor_R[:, :] = rot @ anchor_R
    for j in range(3):
        anchor_t[j] += s[DX + j]
    for j in range(6):
        s[DX + j] = 0.0
    R = anchor_R
    for i in range(base_joints.shape[0]):
        rb = R @ platform_joints[i]
        v = anchor_t + rb - base_joints[i]
        length = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        u = v / length
        row = np.array(
            [
                u[0],
                u[1],
                u[2],
                rb[1] * u[2] - rb[2] * u[1],
                rb[2] * u[0] - rb[0] * u[2],
                rb[0] * u[1] - rb[1] * u[0],
            ]
        )
        lengths[i] = length
        if i < 6:
            J6[i] = row
        else:
            held[6:12] = row
    arm = R @ r_e
    dp = anchor_t + arm - home_p
    turn = R @ R_home.T
    axis = np.array([turn[2, 1] - turn[1, 2], turn[0, 2] - turn[2, 0], turn[1, 0] - turn[0, 1]])
    sin2 = 0.5 * math.sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2])
    cos = 0.5 * (turn[0, 0] + turn[1, 1] + turn[2, 2] - 1.0)
    scale = 0.5 if sin2 < 1e-12 else 0.5 * math.atan2(sin2, cos) / sin2
    for j in range(3):
        held[12 + j] = -dp[j] * held[18 + j]
        held[15 + j] = -axis[j] * scale * held[21 + j]
        held[30 + j] = arm[j]
