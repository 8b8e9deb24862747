r"""Stability margins of the redundant-leg force loop as the runtime runs it.

The loop, one tick ``T`` at a time (``stewart_apc.runtime.loop``):

1. the tick reads the preload ``f_7m`` (the hexapod telemetry's load stud, ``preload_delay``
   old) and the ballscrew position ``x_m`` (the EPOS2 driver cycle's newest state,
   ``position_delay`` old);
2. Eq. 22 (:class:`~stewart_apc.control.force_control.ForceController`, Tustin at ``T``) turns
   ``f_7d - f_7m`` into the spring compression ``Delta x_d``; the position loop
   (:func:`~stewart_apc.control.control_tick.ballscrew_velocity`) sends
   ``u = (x_bd[k] - x_bd[k-1]) / T + K_p (x_bd[k] - x_m)``;
3. the drive applies ``u`` ``command_delay`` later and holds it for a tick (zero-order hold);
   its velocity loop is a first-order lag ``tau_v``
   (:class:`~stewart_apc_drivers.simulated_rig.leg_actuator.RedundantLegActuator`);
4. the ballscrew ``x_b`` compresses the MSD spring of Eq. 21 against the platform, taken as
   stiff (``x_s`` is imposed by the position-controlled legs, as in the simulated rig, so
   the platform's motion is a disturbance, not part of the loop):

   .. math:: \dot v_b = (u - v_b) / \tau_v, \quad \dot x_b = v_b,
             \quad f_7 = k\, x_b + c\, v_b.

Everything is linear (the velocity clamp and Eq. 22's anti-windup clamp are left out), so the
loop is an exact discrete-time state-space model at the tick: the plant is sampled with the
fractional input delay and the measurement ages folded in exactly (no Pade approximation),
and the delayed commands sit in a shift register. The loop is broken at the velocity command,
where the driver's transport delay acts, so the gain margin is the factor on ``u`` (both the
feed-forward and the position path) and the delay margin is the extra command delay that puts
a closed-loop pole on the unit circle (exactly, not estimated from the phase margin: whole
ticks of delay turn the loop's frequency response exactly, the fraction of a tick is swept
on the sampled model). The plant's transition and held response are the drive lag's closed
forms. :mod:`.python_control` computes the same margins with python-control, the
cross-check of the tests. The wrench low-pass of
:class:`~stewart_apc.control.control_tick.ControlTick` acts on the set-point path, outside
this loop (the preload does not move the wrench on a stiff platform), so it does not enter
the margins.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from stewart_apc.arrays import ComplexArray, FloatArray
from stewart_apc.control.force_control import ForceController
from stewart_apc.control.redundant_leg import RedundantLegParams
from stewart_apc.errors import InputError
from stewart_apc.model.description import Platform

DRIVE_LAG = 0.002
"""s: the EPOS2 velocity loop as a first-order lag (the simulated rig's ``tau``)."""
TELEMETRY_AGE = 0.001
"""s: the oldest load-stud reading the tick can get from the hexapod's 1 kHz telemetry."""
_GRID = 4000
_RAMP_HORIZON = 10.0  # s of unit-slope ramp over which the tracking error's peak is taken
_MAX_DELAY_MARGIN = 2.0  # s; a delay margin beyond this is reported as this
_FRACTIONS = 16  # fractions of a tick of extra delay swept for the delay margin


@dataclass(frozen=True)
class LoopModel:
    """The loop broken at the velocity command, one tick per step.

    Open loop: ``X[k+1] = A X[k] + b v[k]`` with ``v`` the command entering the drive,
    ``u_c[k] = c X[k]`` the command the tick computes; closing it is ``v = u_c``, and
    ``L(z) = -c (zI - A)^{-1} b``. ``b_ref`` / ``c_ref`` are the set-point's entry into
    ``X[k+1]`` and into ``u_c``; ``c_force`` reads the true preload ``f_7(t_k)``.
    """

    A: FloatArray
    b: FloatArray
    c: FloatArray
    b_ref: FloatArray
    c_ref: float
    c_force: FloatArray
    tick: float

    def loop_gain(self, frequency_hz: FloatArray | float) -> ComplexArray:
        """``L(e^{j w T})`` at each frequency (Hz, below the tick's Nyquist frequency)."""
        return -self._open_loop(frequency_hz)

    def closed_loop(self, gain: float = 1.0) -> tuple[FloatArray, FloatArray]:
        """``(A_cl, b_cl)``: ``X[k+1] = A_cl X[k] + b_cl f_7d[k]`` with ``v = gain u_c``."""
        return (
            self.A + gain * np.outer(self.b, self.c),
            self.b_ref + gain * self.c_ref * self.b,
        )

    def poles(self, gain: float = 1.0) -> ComplexArray:
        """Closed-loop poles with ``v = gain u_c``; stable when all lie inside the unit circle."""
        return np.linalg.eigvals(self.closed_loop(gain)[0]).astype(np.complex128)

    def tracking(self, frequency_hz: FloatArray | float) -> ComplexArray:
        """Closed-loop ``f_7 / f_7d`` at the ticks, at each frequency (Hz)."""
        return self._closed_loop(frequency_hz)

    # A model's responses are factored once: the margins evaluate each at thousands of
    # frequencies on a grid and then at one frequency at a time while finding a root.
    @cached_property
    def _open_loop(self) -> _FrequencyResponse:
        return _FrequencyResponse.of(self.A, self.b, self.c, self.tick)

    @cached_property
    def _closed_loop(self) -> _FrequencyResponse:
        a, b = self.closed_loop()
        return _FrequencyResponse.of(a, b, self.c_force, self.tick)

    def response(self, setpoint: FloatArray) -> FloatArray:
        """True preload at each tick for the set-point sequence, from rest (linear, so a
        deviation from the operating point)."""
        a, b = self.closed_loop()
        x = np.zeros(len(a))
        out = np.empty(len(setpoint))
        for k, f_d in enumerate(np.asarray(setpoint, float)):
            out[k] = self.c_force @ x
            x = a @ x + b * f_d
        return out


@dataclass(frozen=True)
class StabilityMargins:
    """Gain, phase and delay margins of a loop, however computed.

    ``gain_margin_db`` at ``phase_crossover_hz`` (``inf`` when the phase never crosses
    -180 deg), ``phase_margin_deg`` at ``gain_crossover_hz`` (the loop's bandwidth; ``inf``
    when ``|L|`` never reaches 1), ``delay_margin_s`` the extra command delay that
    destabilises the loop, ``spectral_radius`` the largest closed-loop ``|z|``.
    """

    gain_margin_db: float
    phase_crossover_hz: float
    phase_margin_deg: float
    gain_crossover_hz: float
    delay_margin_s: float
    spectral_radius: float

    @property
    def stable(self) -> bool:
        return self.spectral_radius < 1.0

    def meets(self, phase_margin_deg: float = 45.0, gain_margin_db: float = 6.0) -> bool:
        """Whether the loop is stable with at least these margins."""
        return (
            self.stable
            and self.phase_margin_deg >= phase_margin_deg
            and self.gain_margin_db >= gain_margin_db
        )


@dataclass(frozen=True)
class LoopMargins(StabilityMargins):
    """Margins of the loop broken at the velocity command.

    ``gain_margin_db``: how much the command's gain may grow before a closed-loop pole
    reaches the unit circle (negative: how much it must shrink), at ``phase_crossover_hz``;
    ``inf`` when the phase never crosses -180 deg. ``phase_margin_deg`` at
    ``gain_crossover_hz`` (the smallest over the crossovers; the loop's bandwidth).
    ``delay_margin_s``: the extra command delay that destabilises the loop (negative: the
    delay it must lose; ``-inf`` when no shorter delay helps). ``spectral_radius`` the
    largest closed-loop ``|z|`` and ``oscillation_hz`` that pole's frequency (an unstable
    loop's oscillation); ``ramp_lag_s`` the peak tracking error per N/s of set-point slope
    (``inf`` when unstable). The rest records what was analysed.
    """

    oscillation_hz: float
    ramp_lag_s: float
    tick: float
    position_gain: float
    force_gain: float
    force_filter: float
    command_delay: float
    position_delay: float
    preload_delay: float

    def rate_limit(self, error: float) -> float:
        """The set-point slope (N/s) the loop tracks with at most ``error`` (N) of lag."""
        return error / self.ramp_lag_s

    def describe(self) -> str:
        """One paragraph for a person deciding whether to run."""
        setup = (
            f"Redundant-leg force loop at {1.0 / self.tick:g} Hz (K_i = {self.force_gain:g} 1/s, "
            f"tau = {self.force_filter * 1e3:g} ms, position gain {self.position_gain:g} 1/s; "
            f"command delay {self.command_delay * 1e3:.1f} ms, ballscrew reading "
            f"{self.position_delay * 1e3:.1f} ms old, preload reading "
            f"{self.preload_delay * 1e3:.1f} ms old)"
        )
        if not self.stable:
            fix = (
                f"it needs {-self.delay_margin_s * 1e3:.1f} ms less command delay"
                if math.isfinite(self.delay_margin_s)
                else "no shorter command delay makes it stable"
            )
            return (
                f"{setup}: UNSTABLE, closed-loop pole at |z| = {self.spectral_radius:.3f}: the "
                f"preload oscillates at {self.oscillation_hz:.1f} Hz with an envelope doubling "
                f"every {math.log(2.0) * self.tick / math.log(self.spectral_radius):.2f} s; "
                f"gain margin {self.gain_margin_db:.1f} dB at {self.phase_crossover_hz:.1f} Hz, "
                f"phase margin {self.phase_margin_deg:.0f} deg at "
                f"{self.gain_crossover_hz:.1f} Hz; {fix}. Lower the position gain or the "
                f"force-loop gain, or raise tau."
            )
        verdict = "meets" if self.meets() else "falls short of"
        return (
            f"{setup}: stable; gain margin {self.gain_margin_db:.1f} dB at "
            f"{self.phase_crossover_hz:.1f} Hz, phase margin {self.phase_margin_deg:.0f} deg at "
            f"{self.gain_crossover_hz:.1f} Hz, delay margin {self.delay_margin_s * 1e3:.1f} ms; "
            f"it {verdict} 45 deg and 6 dB. The preload trails a set-point ramp by "
            f"{self.ramp_lag_s * 1e3:.0f} ms times its slope."
        )


def loop_model(
    params: RedundantLegParams,
    tick: float,
    position_gain: float,
    *,
    command_delay: float,
    position_delay: float = 0.0,
    preload_delay: float = TELEMETRY_AGE,
    drive_lag: float = DRIVE_LAG,
) -> LoopModel:
    """The discrete loop of the module docstring for these gains and delays (s)."""
    _check("tick", tick, positive=True)
    _check("position_gain", position_gain)
    _check("drive_lag", drive_lag, positive=True)
    for name, value in (
        ("command_delay", command_delay),
        ("position_delay", position_delay),
        ("preload_delay", preload_delay),
    ):
        _check(name, value)
    k, c = params.msd_stiffness, params.msd_damping
    force_row, position_row = np.array([c, k]), np.array([0.0, 1.0])

    step = _held_input(drive_lag, command_delay, tick, 0.0, tick)
    force_in = _held_input(drive_lag, command_delay, tick, -preload_delay, 0.0)
    position_in = _held_input(drive_lag, command_delay, tick, -position_delay, 0.0)
    depth = max([1, *(-j for j in (*step, *force_in, *position_in) if j < 0)])
    # X = (v_b, x_b | u[k-1] .. u[k-depth] | e[k-1], e_f[k-1], dx_d[k-1])
    n = 2 + depth + 3
    e1, ef1, dx1 = 2 + depth, 3 + depth, 4 + depth

    A = np.zeros((n, n))
    B = np.zeros(n)
    A[:2, :2] = _transition(drive_lag, tick)
    for j, gain in step.items():
        if j == 0:
            B[:2] += gain
        else:
            A[:2, 1 - j] += gain
    B[2] = 1.0
    for i in range(1, depth):
        A[2 + i, 1 + i] = 1.0

    def reading(row: FloatArray, age: float, inputs: dict[int, FloatArray]) -> FloatArray:
        # The state ``age`` before the tick, from the state at the tick and the inputs since.
        back = row @ _transition(drive_lag, -age)
        out = np.zeros(n)
        out[:2] = back
        for j, gain in inputs.items():
            # Only commands already sent can have acted before the tick.
            assert j < 0
            out[1 - j] -= back @ gain
        return out

    y_f = reading(force_row, preload_delay, force_in)
    y_x = reading(position_row, position_delay, position_in)

    force = ForceController(params, tick)
    p, g, h = force.p, force.g, force.h
    unit = np.eye(n)
    error = -y_f
    filtered = p * unit[ef1] + g * (error + unit[e1])
    delta = unit[dx1] + h * (filtered + unit[ef1])
    command = h * (filtered + unit[ef1]) / tick + position_gain * (delta - y_x)
    A[e1], A[ef1], A[dx1] = error, filtered, delta
    b_ref = np.zeros(n)
    b_ref[e1], b_ref[ef1], b_ref[dx1] = 1.0, g, h * g
    c_ref = h * g / tick + position_gain * h * g
    c_force = np.zeros(n)
    c_force[:2] = force_row
    return LoopModel(A, B, command, b_ref, c_ref, c_force, float(tick))


def loop_margins(
    params: RedundantLegParams,
    tick: float,
    position_gain: float,
    *,
    command_delay: float,
    position_delay: float = 0.0,
    preload_delay: float = TELEMETRY_AGE,
    drive_lag: float = DRIVE_LAG,
) -> LoopMargins:
    """Gain, phase and delay margins of the runtime's loop with these gains and delays (s).

    ``command_delay``: from the tick's velocity command to the drive applying it;
    ``position_delay``, ``preload_delay``: the ages of the ballscrew and preload readings
    the tick uses; ``drive_lag``: the drive's velocity loop as a first-order lag.
    """

    _check("command_delay", command_delay)

    def build(extra: float) -> LoopModel:
        return loop_model(
            params,
            tick,
            position_gain,
            command_delay=max(0.0, command_delay + extra),
            position_delay=position_delay,
            preload_delay=preload_delay,
            drive_lag=drive_lag,
        )

    model = build(0.0)
    found = crossover_margins(model)
    return LoopMargins(
        gain_margin_db=found.gain_margin_db,
        phase_crossover_hz=found.phase_crossover_hz,
        phase_margin_deg=found.phase_margin_deg,
        gain_crossover_hz=found.gain_crossover_hz,
        delay_margin_s=_delay_margin(build, found.spectral_radius, command_delay, tick),
        spectral_radius=found.spectral_radius,
        oscillation_hz=_oscillation(model),
        ramp_lag_s=_ramp_lag(model) if found.stable else math.inf,
        tick=float(tick),
        position_gain=float(position_gain),
        force_gain=params.force_gain,
        force_filter=params.force_filter,
        command_delay=float(command_delay),
        position_delay=float(position_delay),
        preload_delay=float(preload_delay),
    )


def crossover_margins(model: LoopModel, points: int = _GRID) -> StabilityMargins:
    """The gain and phase margins of ``model`` at its crossovers and its spectral radius,
    as :func:`loop_margins` finds them, without the delay margin (``nan``): what a search
    over gains needs of each candidate. The crossovers are bracketed on ``points``
    frequencies up to the tick's Nyquist frequency and refined by root finding."""
    radius = _radius(model)
    freqs, loop = _loop_on_grid(model, points)

    def at(f: float) -> complex:
        return complex(model.loop_gain(f)[0])

    crossings = []  # (K at which the Nyquist curve meets -1/K, frequency)
    imag = loop.imag
    for i in np.flatnonzero(np.sign(imag[:-1]) != np.sign(imag[1:])):
        f = _root(lambda x: at(x).imag, freqs[i], freqs[i + 1], xtol=1e-12)
        value = at(f)
        if value.real < 0.0:
            crossings.append((-1.0 / value.real, f))
    if abs(loop[-1].imag) < 1e-9 * max(1.0, abs(loop[-1])) and loop[-1].real < 0.0:
        crossings.append((-1.0 / loop[-1].real, freqs[-1]))
    if radius < 1.0:
        above = [x for x in crossings if x[0] > 1.0]
        factor, f_pc = min(above) if above else (math.inf, math.nan)
    else:
        below = [x for x in crossings if x[0] < 1.0]
        factor, f_pc = max(below) if below else (math.nan, math.nan)

    phases = [
        ((math.degrees(lag) + 180.0) % 360.0 - 180.0, f)
        for f, lag in _gain_crossovers(model, freqs, loop)
    ]
    phase_margin, f_gc = min(phases) if phases else (math.inf, math.nan)
    return StabilityMargins(
        gain_margin_db=20.0 * math.log10(factor) if factor > 0 else math.nan,
        phase_crossover_hz=f_pc,
        phase_margin_deg=phase_margin,
        gain_crossover_hz=f_gc,
        delay_margin_s=math.nan,
        spectral_radius=radius,
    )


def runtime_loop_margins(
    platform: Platform,
    params: RedundantLegParams,
    rate_hz: float,
    position_gain: float,
    cycle_hz: float,
    *,
    command_delay: float | None = None,
    position_delay: float = 0.0,
    preload_delay: float = TELEMETRY_AGE,
    delay_scale: float = 1.0,
) -> LoopMargins:
    """:func:`loop_margins` for a runtime configuration: a rig's ``rate_hz``,
    ``[force_control]`` gains and the redundant leg's driver ``cycle_hz``.

    The default delays bound the driver cycle: a command waits up to one driver period for
    the cycle's write, and the write itself may take up to another on a busy RS232 link
    (``2 / cycle_hz`` in all, all of it on the command: the worst split), while the state
    the tick reads is then fresh (``position_delay = 0``). The preload reading is at most
    one telemetry period old (docs/loop-analysis.md, "The delays, measured").
    ``delay_scale`` multiplies all three (2 for the design check at twice the measured
    delay). ``platform`` is the rig's: the redundant leg's gravity does
    not enter the linear loop, its safe margin sizes the rate limit (see
    :meth:`LoopMargins.rate_limit` with ``platform.limits.margin``).
    """
    tick, delays = _runtime_delays(
        platform, rate_hz, cycle_hz, command_delay, position_delay, preload_delay, delay_scale
    )
    return loop_margins(params, tick, position_gain, **delays)


def runtime_loop_stable(
    platform: Platform,
    params: RedundantLegParams,
    rate_hz: float,
    position_gain: float,
    cycle_hz: float,
    *,
    delay_scale: float = 1.0,
) -> bool:
    """Whether :func:`runtime_loop_margins` would call the loop stable, from its poles
    alone: what a run's start needs, without the margins' frequency sweeps."""
    tick, delays = _runtime_delays(
        platform, rate_hz, cycle_hz, None, 0.0, TELEMETRY_AGE, delay_scale
    )
    return _radius(loop_model(params, tick, position_gain, **delays)) < 1.0


def _runtime_delays(
    platform: Platform,
    rate_hz: float,
    cycle_hz: float,
    command_delay: float | None,
    position_delay: float,
    preload_delay: float,
    delay_scale: float,
) -> tuple[float, dict[str, float]]:
    """The tick and the delays :func:`runtime_loop_margins` analyses."""
    _check("rate_hz", rate_hz, positive=True)
    _check("cycle_hz", cycle_hz, positive=True)
    _check("delay_scale", delay_scale, positive=True)
    if not isinstance(platform, Platform):
        raise InputError("platform", platform, "must be a Platform")
    command = 2.0 / cycle_hz if command_delay is None else command_delay
    return 1.0 / rate_hz, {
        "command_delay": command * delay_scale,
        "position_delay": position_delay * delay_scale,
        "preload_delay": preload_delay * delay_scale,
    }


def _held_input(
    lag: float, delay: float, tick: float, t0: float, t1: float
) -> dict[int, FloatArray]:
    """``int_{t0}^{t1} e^{a (t1 - s)} b u(s) ds`` as ``{j: g_j}`` with the integral
    ``sum_j g_j u[k + j]``: the command ``u[k + j]`` acts over
    ``[j T + delay, (j + 1) T + delay)``, times relative to tick ``k``."""
    out: dict[int, FloatArray] = {}
    eps = 1e-12 * tick
    s = t0
    while s < t1 - eps:
        j = math.floor((s - delay) / tick + 1e-9)
        end = min(t1, (j + 1) * tick + delay)
        g = _transition(lag, t1 - end) @ _held_response(lag, end - s)
        out[j] = out.get(j, 0.0) + g
        s = end
    return out


def _transition(lag: float, span: float) -> FloatArray:
    """``e^{a t}`` of the drive and ballscrew, ``v_b' = (u - v_b) / tau_v``, ``x_b' = v_b``,
    on ``(v_b, x_b)`` (``span`` may be negative: back in time)."""
    decay = math.exp(-span / lag)
    return np.array([[decay, 0.0], [lag * (1.0 - decay), 1.0]])


def _held_response(lag: float, span: float) -> FloatArray:
    """``int_0^span e^{a s} ds b``: ``(v_b, x_b)`` after a unit command held ``span`` from
    rest."""
    rise = 1.0 - math.exp(-span / lag)
    return np.array([rise, span - lag * rise])


@dataclass(frozen=True)
class _FrequencyResponse:
    """``c (zI - a)^{-1} b`` at ``z = e^{j 2 pi f T}``, with ``a`` factored once: balanced
    (``a = S a_s S^-1``, ``S`` diagonal: the loop's states range from metres to newtons)
    and ``a_s = Q R Q^H`` (complex Schur: ``Q`` unitary, ``R`` upper triangular), so that
    each frequency is a back substitution through ``zI - R`` (``b`` here is
    ``Q^H S^-1 b``, ``c`` is ``c S Q``), done for all frequencies at once one state at a
    time. As accurate as an LU solve of ``zI - a`` at each frequency, at a fraction of
    its cost."""

    triangular: ComplexArray
    b: ComplexArray
    c: ComplexArray
    tick: float

    @classmethod
    def of(cls, a: FloatArray, b: FloatArray, c: FloatArray, tick: float) -> _FrequencyResponse:
        # Imported here, as scipy.optimize is in _root: a run's start needs only poles.
        from scipy.linalg import matrix_balance, schur

        balanced, (scale, _) = matrix_balance(a, permute=False, separate=True)
        triangular, q = schur(balanced, output="complex")
        return cls(triangular, q.conj().T @ (b / scale), (c * scale) @ q, tick)

    def __call__(self, frequency_hz: FloatArray | float) -> ComplexArray:
        """The response at each frequency (Hz)."""
        f = np.atleast_1d(np.asarray(frequency_hz, float))
        z = np.exp(2j * np.pi * f * self.tick)
        r = self.triangular
        # Column by column, in elementwise products: OpenBLAS splits a matrix product this
        # long over the cores, which took three times the CPU of the sums on two busy ones.
        x = np.repeat(self.b[:, None], len(f), axis=1)
        response: ComplexArray = np.zeros(len(f), complex)
        for i in reversed(range(len(r))):
            x[i] /= z - r[i, i]
            x[:i] += r[:i, i, None] * x[i]
            response += self.c[i] * x[i]
        return response


def _loop_on_grid(model: LoopModel, points: int = _GRID) -> tuple[FloatArray, ComplexArray]:
    """The frequencies the margins are searched on (Hz, up to the tick's Nyquist) and the
    loop gain at each."""
    nyquist = 0.5 / model.tick
    freqs = np.unique(np.concatenate([np.geomspace(1e-3, nyquist, points), [nyquist]]))
    return freqs, model.loop_gain(freqs)


def _gain_crossovers(
    model: LoopModel, freqs: FloatArray, loop: ComplexArray
) -> list[tuple[float, float]]:
    """Each frequency (Hz) where ``|L| = 1`` with the phase lag (rad, in ``[0, 2 pi)``)
    that would put ``L`` on -1 there: ``(pi + angle L) mod 2 pi``."""

    def gap(f: float) -> float:
        return float(abs(model.loop_gain(f)[0])) - 1.0

    magnitude = np.abs(loop) - 1.0
    out = []
    for i in np.flatnonzero(np.sign(magnitude[:-1]) != np.sign(magnitude[1:])):
        f = _root(gap, freqs[i], freqs[i + 1], xtol=1e-12)
        out.append((f, (math.pi + float(np.angle(model.loop_gain(f)[0]))) % (2.0 * math.pi)))
    return out


def _ticks_to_instability(model: LoopModel, shift: int) -> float:
    """How many whole ticks of extra command delay the stable loop ``model z^-shift``
    tolerates, as a real number: the smallest ``lag / (2 pi f T)`` over its gain
    crossovers.

    A whole tick of command delay multiplies ``L(z)`` by ``z^-1`` exactly, which turns
    ``L`` by ``2 pi f T`` at every ``f`` and leaves ``|L|`` as it is; so ``model`` may hold
    only the fraction of a tick of the command delay, and ``shift`` the whole ticks, and
    the loop with ``q`` extra ticks has a pole on the unit circle when this equals ``q``.
    ``inf`` when ``|L|`` never reaches 1."""
    freqs, loop = _loop_on_grid(model)
    turn = 2.0 * math.pi * model.tick
    return min(
        (
            ((lag - turn * f * shift) % (2.0 * math.pi)) / (turn * f)
            for f, lag in _gain_crossovers(model, freqs, loop)
        ),
        default=math.inf,
    )


def _root(f: Callable[[float], float], lo: float, hi: float, xtol: float) -> float:
    """The root of ``f`` bracketed by ``lo`` and ``hi`` (Brent's method). scipy.optimize
    is imported here, not with the module: it takes a third of a second, and a run's start
    needs only the loop's poles (:func:`runtime_loop_stable`)."""
    from scipy.optimize import brentq

    return float(brentq(f, lo, hi, xtol=xtol))


def _radius(model: LoopModel) -> float:
    return float(np.max(np.abs(model.poles())))


def _oscillation(model: LoopModel) -> float:
    """The frequency (Hz) of the closed-loop pole of largest ``|z|``."""
    poles = model.poles()
    return abs(float(np.angle(poles[np.argmax(np.abs(poles))]))) / (2.0 * math.pi * model.tick)


def _delay_margin(
    build: Callable[[float], LoopModel], radius: float, command_delay: float, tick: float
) -> float:
    """The extra command delay at which the spectral radius reaches 1.

    Stable loop: an extra delay ``q T + s`` (``q`` whole ticks, ``0 <= s < T``) is the
    loop with ``s`` more, times ``z^-q``. So the fraction ``s`` is swept over one tick in
    :data:`_FRACTIONS` steps (each loop checked stable by its poles), and for each the
    whole ticks it tolerates, ``G(s)`` (:func:`_ticks_to_instability`), come from the
    frequency response of a loop holding only the fraction of a tick of its command delay
    (a few states, where the whole delay at 1 kHz takes a hundred): ``q T + s`` is stable
    while ``q < G(s)``. The margin is ``q T + s`` with ``q`` the smallest whole number
    ``G`` reaches over the tick and ``s`` where it first does (bisection). A fractional
    delay also changes ``|L|`` (the held command's interpolation), which ``G(s)`` keeps
    and a phase-margin estimate misses. Unstable loop: the delay it must lose, by
    bisection on the closed-loop poles."""
    if radius < 1.0:

        def ticks(s: float) -> float:
            whole = math.floor((command_delay + s) / tick + 1e-9)
            return _ticks_to_instability(build(s - whole * tick), whole)

        fractions = np.linspace(0.0, tick, _FRACTIONS + 1)
        found = []
        for k, s in enumerate(fractions):
            if _radius(build(float(s))) >= 1.0:  # unstable within the first tick of extra delay
                return _root(lambda d: _radius(build(d)) - 1.0, fractions[k - 1], s, xtol=1e-7)
            found.append(ticks(float(s)))
        if not math.isfinite(min(found)):
            return _MAX_DELAY_MARGIN
        q = math.ceil(min(found))
        first = next(k for k, g in enumerate(found) if g <= q)
        if first == 0:
            return min(q * tick, _MAX_DELAY_MARGIN)
        s = _root(lambda d: ticks(d) - q, fractions[first - 1], fractions[first], xtol=1e-7)
        return min(q * tick + s, _MAX_DELAY_MARGIN)
    grid = np.linspace(0.0, -command_delay, 33)
    for lo, hi in itertools.pairwise(grid):
        if _radius(build(hi)) < 1.0:
            return _root(lambda d: _radius(build(d)) - 1.0, hi, lo, xtol=1e-7)
    return -math.inf


def _ramp_lag(model: LoopModel) -> float:
    t = np.arange(round(_RAMP_HORIZON / model.tick), dtype=np.float64) * model.tick
    return float(np.max(t - model.response(t)))


def _check(name: str, value: object, positive: bool = False) -> None:
    if (
        isinstance(value, bool)
        or not isinstance(value, int | float)
        or not math.isfinite(value)
        or value < 0.0
        or (positive and value == 0.0)
    ):
        raise InputError(
            name,
            value,
            "must be a positive finite number" if positive else "must be a finite number >= 0",
        )
