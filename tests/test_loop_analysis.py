"""The runtime's redundant-leg loop: the linear model against the loop it describes.

The time-domain reference is the runtime's own force path (``ControlTick.command``: Eq. 22
and the ballscrew position loop) driving the simulated rig's ``RedundantLegActuator``
stepped at the hexapod simulator's 1 kHz, with the transport delays of the driver cycle and
the telemetry as whole milliseconds.
"""

import itertools
import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.optimize import brentq
from stewart_apc_drivers.simulated_rig.leg_actuator import RedundantLegActuator

from stewart_apc.control.control_tick import ControlTick, Desired, Measurement
from stewart_apc.control.force_control import ForceController
from stewart_apc.control.loop_analysis import (
    DRIVE_LAG,
    LoopMargins,
    loop_margins,
    loop_model,
    runtime_loop_margins,
    runtime_loop_stable,
)
from stewart_apc.control.python_control import python_control_margins
from stewart_apc.control.redundant_leg import RIG_TABLE_5, TABLE_5, TABLE_6, leg_parameters
from stewart_apc.dynamics import make_model
from stewart_apc.errors import InputError
from stewart_apc.model.platform_files import load_platform
from stewart_apc.preload.registry import load_strategy

TICK = 0.01
STEP = 0.001  # s, the hexapod simulator's cycle, which advances the actuator
ZERO = np.zeros(6)
PLATFORM = load_platform("paper-inner")
# The simulated rig's worst phase: the command waits a driver period for the cycle's write
# and another until the simulated drive takes it; the state read is then fresh.
MEASURED = {"command_delay": 0.020, "position_delay": 0.0, "preload_delay": 0.001}
OLD = (TABLE_5, 30.0)  # rigs/sim.toml before the analysis
NEW = (RIG_TABLE_5, 1.0)
HOLD = -150.0  # N, the inner leg pulls


def delays_ms(delays):
    return tuple(
        round(delays[k] * 1e3) for k in ("command_delay", "position_delay", "preload_delay")
    )


def run_leg(
    params,
    position_gain,
    setpoint,
    ticks,
    delays=MEASURED,
    max_velocity=0.05,
    tick=None,
    wrench=None,
):
    """The runtime's loop in-process: each tick reads the preload and the ballscrew as old
    as ``delays`` say, runs the force path (or the whole ``tick`` with ``wrench(k)``), and the
    command reaches the actuator ``command_delay`` later. Returns the true preload at each
    tick and the commanded preload."""
    command_ms, position_ms, preload_ms = delays_ms(delays)
    per_tick = round(TICK / STEP)
    params = leg_parameters(PLATFORM, params)
    control = tick or ControlTick(None, None, None, params, TICK, position_gain, max_velocity)
    leg = RedundantLegActuator(params, HOLD)
    control.start(HOLD, 0.0)
    offset = leg.x_b - control.target
    preload, ballscrew = [leg.preload(0.0, 0.0)], [leg.x_b]
    due: dict[int, float] = {}
    true, commanded = np.empty(ticks), np.empty(ticks)
    desired = Desired(PLATFORM.home, ZERO, ZERO, 0.0)
    for n in range(ticks * per_tick):
        if n % per_tick == 0:
            k = n // per_tick
            true[k] = preload[n]
            f_m = preload[max(0, n - preload_ms)]
            measurement = Measurement(
                k * TICK,
                ZERO if wrench is None else wrench(k),
                np.array([f_m]),
                ballscrew[max(0, n - position_ms)] - offset,
            )
            if tick is None:
                commanded[k] = setpoint(k * TICK)
                due[n + command_ms] = control.command(commanded[k], f_m, desired, measurement)
            else:
                out = control(desired, measurement)
                commanded[k] = out.solution.preload[0]
                due[n + command_ms] = out.velocity
        if n in due:
            leg.plant(due.pop(n), STEP)
        preload.append(leg.preload(0.0, STEP))
        ballscrew.append(leg.x_b)
    return true, commanded


def measured_response(params, position_gain, frequency, delays, amplitude=20.0):
    """Closed-loop ``f_7 / f_7d`` at ``frequency`` from a sine of the set-point, by least
    squares over whole periods after three seconds of settling."""
    ticks = round((3.0 + math.ceil(8.0 * frequency) / frequency) / TICK)

    def setpoint(t):
        return HOLD + amplitude * math.sin(2.0 * math.pi * frequency * t)

    true, _ = run_leg(params, position_gain, setpoint, ticks, delays)
    t = np.arange(ticks) * TICK
    keep = t >= 3.0
    w = 2.0 * math.pi * frequency * t[keep]
    basis = np.column_stack([np.sin(w), np.cos(w), np.ones_like(w)])
    s, c, _ = np.linalg.lstsq(basis, true[keep], rcond=None)[0]
    return (s + 1j * c) / amplitude


CASES = {
    "new defaults": (*NEW, MEASURED),
    "paper Table 5, position gain 5": (
        TABLE_5,
        5.0,
        {**MEASURED, "command_delay": 0.015, "position_delay": 0.005},
    ),
    "old defaults, stable phase": (
        *OLD,
        {**MEASURED, "command_delay": 0.011, "position_delay": 0.010},
    ),
    "new defaults, twice the delay": (*NEW, {k: 2 * v for k, v in MEASURED.items()}),
}


@pytest.mark.parametrize("case", CASES)
def test_model_predicts_the_simulated_leg_amplitude_and_phase(case):
    params, gain, delays = CASES[case]
    model = loop_model(leg_parameters(PLATFORM, params), TICK, gain, **delays)
    for frequency in (0.3, 1.0, 2.0, 4.0, 8.0):
        predicted = model.tracking(frequency)[0]
        measured = measured_response(params, gain, frequency, delays)
        # Residuals come from the actuator's 1 kHz Euler step; 4 % and 1.5 deg hold them
        # with room, near the old defaults' 10 Hz resonance too.
        assert abs(measured) == pytest.approx(abs(predicted), rel=0.04), frequency
        phase = math.degrees(np.angle(measured / predicted))
        assert abs(phase) < 1.5, frequency


@pytest.mark.parametrize(
    "case, tolerance", [("new defaults", 0.02), ("old defaults, stable phase", 0.08)]
)
def test_model_predicts_the_simulated_step_response(case, tolerance):
    # Relative to the step; the old defaults ring at 10 Hz with 8 deg of phase margin, which
    # magnifies the actuator's 1 kHz discretisation in the time domain.
    params, gain, delays = CASES[case]
    step = 20.0
    ticks = 300
    true, _ = run_leg(params, gain, lambda t: HOLD + (step if t > 0.0 else 0.0), ticks, delays)
    model = loop_model(leg_parameters(PLATFORM, params), TICK, gain, **delays)
    predicted = HOLD + model.response(np.r_[0.0, np.full(ticks - 1, step)])
    assert np.max(np.abs(true - predicted)) < tolerance * step


def test_gain_the_model_calls_unstable_grows_and_the_new_defaults_settle():
    params, gain = OLD
    old = loop_margins(leg_parameters(PLATFORM, params), TICK, gain, **MEASURED)
    assert not old.stable
    assert old.gain_margin_db < 0.0 and old.phase_margin_deg < 0.0 and old.delay_margin_s < 0.0
    # Without the velocity clamp the oscillation stays linear and grows as the pole says.
    kick = lambda t: HOLD + (10.0 if t > 0.0 else 0.0)  # noqa: E731
    true, _ = run_leg(params, gain, kick, 150, max_velocity=1e3)
    swing = true[1:] - true[:-1]
    peaks = [np.max(np.abs(swing[i : i + 25])) for i in range(25, 150, 25)]
    assert all(b > 1.5 * a for a, b in itertools.pairwise(peaks))
    growth = (peaks[-1] / peaks[0]) ** (1.0 / (25 * (len(peaks) - 1)))
    assert growth == pytest.approx(old.spectral_radius, rel=0.005)
    spectrum = np.abs(np.fft.rfft(swing[50:] * np.hanning(len(swing[50:]))))
    frequency = np.fft.rfftfreq(len(swing[50:]), TICK)[np.argmax(spectrum)]
    assert frequency == pytest.approx(old.oscillation_hz, abs=0.7)
    # With the rig's clamp it is the limit cycle the rig showed: the pulling leg pushes.
    clamped, _ = run_leg(params, gain, kick, 400)
    assert clamped[200:].max() > 0.0 and clamped[200:].max() - clamped[200:].min() > 400.0

    params, gain = NEW
    new = loop_margins(leg_parameters(PLATFORM, params), TICK, gain, **MEASURED)
    assert new.stable
    true, _ = run_leg(params, gain, kick, 300)
    assert np.max(np.abs(true[200:] - (HOLD + 10.0))) < 0.05


@pytest.mark.parametrize("case", CASES)
def test_gain_margin_is_where_the_closed_loop_poles_cross_the_unit_circle(case):
    params, gain, delays = CASES[case]
    params = leg_parameters(PLATFORM, params)
    margins = loop_margins(params, TICK, gain, **delays)
    model = loop_model(params, TICK, gain, **delays)

    def radius(k):
        return np.max(np.abs(model.poles(k))) - 1.0

    crossing = brentq(radius, 1.0, 10.0, xtol=1e-10)
    assert 20.0 * math.log10(crossing) == pytest.approx(margins.gain_margin_db, abs=1e-3)


@pytest.mark.parametrize("case", CASES)
def test_delay_margin_puts_a_pole_on_the_unit_circle_near_the_phase_margin_estimate(case):
    params, gain, delays = CASES[case]
    params = leg_parameters(PLATFORM, params)
    margins = loop_margins(params, TICK, gain, **delays)

    def radius(extra):
        more = {**delays, "command_delay": delays["command_delay"] + extra}
        return np.max(np.abs(loop_model(params, TICK, gain, **more).poles()))

    dm = margins.delay_margin_s
    assert radius(0.98 * dm) < 1.0 < radius(1.02 * dm)
    estimate = math.radians(margins.phase_margin_deg) / (2 * math.pi * margins.gain_crossover_hz)
    if margins.phase_margin_deg > 30.0:
        assert dm == pytest.approx(estimate, rel=0.1)
    else:
        # Near 10 Hz a fractional extra delay of the held command also lowers the sampled
        # loop's gain (the hold's interpolation), which the phase-only estimate misses; with
        # 0.7 dB of gain margin that doubles the tolerated delay.
        assert estimate < dm < 3.0 * estimate


def pulse_response(a, b, row, tick, delay, z):
    """``row (zI - Phi)^-1 (G_0 + G_1 / z) z^-n``: the plant sampled with the input delayed
    by ``delay = n T + d``, the modified z-transform, one output path at a time."""
    n, d = divmod(delay, tick)
    n = round(n)

    def hold(span):
        block = np.zeros((3, 3))
        block[:2, :2], block[:2, 2] = a * span, b * span
        e = expm(block)
        return e[:2, :2], e[:2, 2]

    phi, _ = hold(tick)
    late, g_late = hold(tick - d)
    _, g_early = hold(d)
    g0, g1 = g_late, late @ g_early
    return np.array(
        [row @ np.linalg.solve(zz * np.eye(2) - phi, g0 + g1 / zz) * zz ** (-n) for zz in z]
    )


@pytest.mark.parametrize("case", CASES)
def test_loop_gain_matches_an_independent_transfer_function_product(case):
    params, gain, delays = CASES[case]
    params = leg_parameters(PLATFORM, params)
    freqs = np.geomspace(0.05, 49.0, 60)
    z = np.exp(2j * math.pi * freqs * TICK)
    a = np.array([[-1.0 / DRIVE_LAG, 0.0], [1.0, 0.0]])
    b = np.array([1.0 / DRIVE_LAG, 0.0])
    command, position, preload = (
        delays[k] for k in ("command_delay", "position_delay", "preload_delay")
    )
    # Delays commute with the linear plant: each measurement path sees the sum.
    to_force = pulse_response(
        a, b, np.array([params.msd_damping, params.msd_stiffness]), TICK, command + preload, z
    )
    to_position = pulse_response(a, b, np.array([0.0, 1.0]), TICK, command + position, z)
    eq22 = ForceController(params, TICK)
    zi = 1.0 / z
    low_pass = eq22.g * (1 + zi) / (1 - eq22.p * zi)
    integrator = eq22.h * (1 + zi) / (1 - zi)
    feed = ((1 - zi) / TICK + gain) * low_pass * integrator
    expected = feed * to_force + gain * to_position
    np.testing.assert_allclose(
        loop_model(params, TICK, gain, **delays).loop_gain(freqs), expected, rtol=1e-8
    )


def test_runtime_defaults_meet_45_deg_and_6_db_at_twice_the_measured_delay():
    params = leg_parameters(PLATFORM, RIG_TABLE_5)
    for scale in (1.0, 2.0):
        margins = runtime_loop_margins(PLATFORM, params, 100.0, NEW[1], 100.0, delay_scale=scale)
        assert margins.meets(45.0, 6.0), margins.describe()
    # Every phase of the driver cycle: command plus state age is two driver periods.
    for command in (0.010, 0.015, 0.020):
        margins = runtime_loop_margins(
            PLATFORM,
            params,
            100.0,
            NEW[1],
            100.0,
            command_delay=command,
            position_delay=0.020 - command,
            delay_scale=2.0,
        )
        assert margins.meets(45.0, 6.0), margins.describe()


def test_old_rig_defaults_are_unstable_at_the_worst_phase_and_marginal_at_the_best():
    params = leg_parameters(PLATFORM, TABLE_5)
    worst = runtime_loop_margins(PLATFORM, params, 100.0, 30.0, 100.0)
    assert not worst.stable and "UNSTABLE" in worst.describe()
    best = runtime_loop_margins(
        PLATFORM, params, 100.0, 30.0, 100.0, command_delay=0.011, position_delay=0.010
    )
    assert best.stable and best.phase_margin_deg < 15.0 and best.gain_margin_db < 1.5
    assert 9.0 < best.gain_crossover_hz < 11.0  # the 10 Hz the rig showed


@pytest.mark.parametrize("table", [TABLE_5, RIG_TABLE_5], ids=["paper", "rig"])
def test_a_runs_start_calls_the_loop_stable_exactly_when_its_margins_do(table):
    """The poles alone (what a run checks before it starts) against the full margins,
    over position gains from well inside to well past the stability limit."""
    params = leg_parameters(PLATFORM, table)
    verdicts = []
    for gain, scale in ((0.5, 2.0), (5.0, 1.0), (30.0, 1.0), (60.0, 2.0)):
        margins = runtime_loop_margins(PLATFORM, params, 100.0, gain, 100.0, delay_scale=scale)
        stable = runtime_loop_stable(PLATFORM, params, 100.0, gain, 100.0, delay_scale=scale)
        assert stable == margins.stable, (gain, margins.describe())
        verdicts.append(stable)
    assert verdicts[0] and not verdicts[-1]  # both verdicts are exercised


def test_paper_table_5_cannot_reach_6_db_at_twice_the_delay_with_any_position_gain():
    params = leg_parameters(PLATFORM, TABLE_5)
    for gain in (0.25, 1.0, 2.0, 5.0):
        margins = runtime_loop_margins(PLATFORM, params, 100.0, gain, 100.0, delay_scale=2.0)
        assert margins.gain_margin_db < 6.0


def test_table_6_meets_the_margins_with_the_rig_position_gain():
    params = leg_parameters(PLATFORM, TABLE_6)
    margins = runtime_loop_margins(PLATFORM, params, 100.0, NEW[1], 100.0, delay_scale=2.0)
    assert margins.meets(45.0, 6.0), margins.describe()


def test_paper_tables_keep_their_published_force_gains():
    assert (TABLE_5.force_gain, TABLE_5.force_filter) == (10.0, 0.01)
    assert (TABLE_6.force_gain, TABLE_6.force_filter) == (2.0, 0.016)
    assert RIG_TABLE_5 == replace(TABLE_5, force_filter=0.04)


def test_ramp_lag_is_one_over_the_force_gain_and_sizes_the_rate_limit():
    params = leg_parameters(PLATFORM, RIG_TABLE_5)
    margins = runtime_loop_margins(PLATFORM, params, 100.0, NEW[1], 100.0)
    # Type 1 through Eq. 22's integrator: the steady ramp error is slope / K_i.
    assert margins.ramp_lag_s == pytest.approx(1.0 / params.force_gain, rel=0.05)
    rate = margins.rate_limit(PLATFORM.limits.margin)
    assert rate == pytest.approx(PLATFORM.limits.margin * params.force_gain, rel=0.05)
    slope = 250.0
    true, _ = run_leg(*NEW, lambda t: HOLD - slope * t, 300)
    lag = (HOLD - slope * np.arange(300) * TICK) - true
    assert np.max(np.abs(lag)) <= slope * margins.ramp_lag_s * 1.05


# (gains, position gain, rate Hz, delay scale) of the runtime's loop, driver cycle 100 Hz
CROSS_CHECKED = {
    "Table 5, 100 Hz": (TABLE_5, 1.0, 100.0, 1.0),
    "Table 5, 100 Hz, twice the delay": (TABLE_5, 1.0, 100.0, 2.0),
    "rig Table 5, 100 Hz": (RIG_TABLE_5, 1.0, 100.0, 1.0),
    "rig Table 5, 1 kHz, twice the delay": (RIG_TABLE_5, 1.0, 1000.0, 2.0),
    "Table 6, 100 Hz, twice the delay": (TABLE_6, 1.0, 100.0, 2.0),
    "Table 6, 1 kHz": (TABLE_6, 1.0, 1000.0, 1.0),
    "Table 6, 1 kHz, twice the delay": (TABLE_6, 1.0, 1000.0, 2.0),
    "old defaults, 100 Hz (unstable)": (TABLE_5, 30.0, 100.0, 1.0),
    "old defaults, 1 kHz, twice the delay (unstable)": (TABLE_5, 30.0, 1000.0, 2.0),
}


def cross_checked(case):
    params, gain, rate, scale = CROSS_CHECKED[case]
    params = leg_parameters(PLATFORM, params)
    ours = runtime_loop_margins(PLATFORM, params, rate, gain, 100.0, delay_scale=scale)
    delays = {
        "command_delay": ours.command_delay,
        "position_delay": ours.position_delay,
        "preload_delay": ours.preload_delay,
    }
    model = loop_model(params, 1.0 / rate, gain, **delays)
    return ours, python_control_margins(model), model


@pytest.mark.parametrize("case", CROSS_CHECKED)
def test_python_control_finds_the_same_margins_and_crossovers(case):
    ours, theirs, _ = cross_checked(case)
    # The tolerances of docs/loop-analysis.md, "Cross-checked by python-control".
    assert theirs.gain_margin_db == pytest.approx(ours.gain_margin_db, abs=0.01)
    assert theirs.phase_margin_deg == pytest.approx(ours.phase_margin_deg, abs=0.01)
    assert theirs.phase_crossover_hz == pytest.approx(ours.phase_crossover_hz, rel=1e-4)
    assert theirs.gain_crossover_hz == pytest.approx(ours.gain_crossover_hz, rel=1e-4)
    assert theirs.stable == ours.stable == ("unstable" not in case)
    assert theirs.spectral_radius == pytest.approx(ours.spectral_radius, rel=1e-9)
    assert theirs.meets() == ours.meets()
    if ours.stable and ours.phase_margin_deg > 30.0:
        # python-control's delay margin is the phase-margin estimate; ours is exact.
        assert theirs.delay_margin_s == pytest.approx(ours.delay_margin_s, rel=0.1)


@pytest.mark.parametrize("case", CROSS_CHECKED)
def test_a_simulation_of_the_model_grows_just_past_the_gain_margin_and_not_before(case):
    # The referee of both: the closed loop stepped in time from a kick, with the command's
    # gain 0.1 dB either side of the margin both computations found.
    ours, _, model = cross_checked(case)
    steps = round(60.0 / model.tick)  # a minute: slow poles near 1 grow visibly by then
    for offset, grows in ((-0.1, False), (0.1, True)):
        a, _ = model.closed_loop(10.0 ** ((ours.gain_margin_db + offset) / 20.0))
        x = np.ones(len(a))
        peaks = []
        for _ in range(4):
            peak = 0.0
            for _ in range(steps // 4):
                x = a @ x
                peak = max(peak, float(np.abs(x).max()))
            peaks.append(peak)
        assert (peaks[-1] > peaks[-2]) == grows, (offset, peaks)


def test_describe_is_one_paragraph_with_the_margins():
    margins = runtime_loop_margins(
        PLATFORM, leg_parameters(PLATFORM, RIG_TABLE_5), 100.0, 1.0, 100.0
    )
    text = margins.describe()
    assert "\n" not in text
    for number in (
        f"{margins.gain_margin_db:.1f} dB",
        f"{margins.phase_margin_deg:.0f} deg",
        f"{margins.delay_margin_s * 1e3:.1f} ms",
    ):
        assert number in text
    assert isinstance(margins, LoopMargins)


@pytest.mark.parametrize(
    "field, kwargs",
    [
        ("tick", {"tick": 0.0}),
        ("command_delay", {"command_delay": -0.001}),
        ("preload_delay", {"preload_delay": math.nan}),
        ("position_gain", {"position_gain": -1.0}),
        ("drive_lag", {"drive_lag": 0.0}),
    ],
)
def test_bad_loop_arguments_raise_input_error(field, kwargs):
    args = {"tick": TICK, "position_gain": 1.0, "command_delay": 0.02, **kwargs}
    with pytest.raises(InputError) as error:
        loop_margins(TABLE_5, **args)
    assert error.value.field == field


def test_bad_runtime_arguments_raise_input_error():
    with pytest.raises(InputError) as error:
        runtime_loop_margins(PLATFORM, TABLE_5, 100.0, 1.0, 0.0)
    assert error.value.field == "cycle_hz"


NOISE = np.array([6.0, 6.0, 6.0, 0.3, 0.3, 0.3])  # the AMTI cell's band (load-cell simulator)
CONDITIONING = {"wrench_cutoff_hz": 2.0, "preload_deadband": 15.0, "preload_rate_limit": 250.0}


def hold_still(params, gain, conditioning, delays, seconds=8.0):
    limits = replace(PLATFORM.limits, margin=25.0)  # rigs/sim.toml
    tick = ControlTick(
        make_model("static", PLATFORM),
        load_strategy("interval"),
        limits,
        leg_parameters(PLATFORM, params),
        TICK,
        gain,
        0.05,
        **conditioning,
    )
    rng = np.random.default_rng(0)
    noise = rng.uniform(-1.0, 1.0, (round(seconds / TICK), 6)) * NOISE
    true, commanded = run_leg(
        params, gain, None, len(noise), delays, tick=tick, wrench=lambda k: noise[k]
    )
    settled = slice(round(3.0 / TICK), None)
    return np.ptp(commanded[settled]), np.ptp(true[settled])


def test_holding_still_with_load_cell_noise_the_preload_ripple_drops():
    stable_phase = CASES["old defaults, stable phase"][2]
    before = hold_still(*OLD, {}, stable_phase)
    after = hold_still(*NEW, CONDITIONING, MEASURED)
    # Commanded and measured preload, peak to peak over 5 s (see docs/loop-analysis.md).
    assert before[0] > 40.0 and before[1] > 60.0
    assert after[0] < 3.0 and after[1] < 3.0
