"""The control tick's set-point conditioning: wrench low-pass, preload deadband and rate limit."""

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy import signal

from stewart_apc.control.control_tick import (
    ControlTick,
    Desired,
    Measurement,
    WrenchLowPass,
    butterworth_low_pass,
    condition_preload,
    steady_state,
)
from stewart_apc.control.redundant_leg import RIG_TABLE_5, leg_parameters
from stewart_apc.dynamics import make_model
from stewart_apc.errors import InputError
from stewart_apc.model.platform_files import load_platform
from stewart_apc.preload.problem import PreloadProblem, Status
from stewart_apc.preload.registry import load_strategy

TICK = 0.01
ZERO = np.zeros(6)
PLATFORM = load_platform("paper-inner")
LIMITS = replace(PLATFORM.limits, margin=25.0)  # rigs/sim.toml
NOISE = np.array([6.0, 6.0, 6.0, 0.3, 0.3, 0.3])  # the AMTI cell's band (load-cell simulator)
CONDITIONING = {"wrench_cutoff_hz": 2.0, "preload_deadband": 15.0, "preload_rate_limit": 250.0}


@pytest.mark.parametrize("order", [1, 2])
def test_wrench_low_pass_is_the_butterworth_filter_started_at_steady_state(order):
    rng = np.random.default_rng(1)
    wrench = rng.normal(size=(200, 6)) + np.arange(6)
    low_pass = WrenchLowPass(3.0, TICK, order)
    out = np.array([low_pass(w) for w in wrench])
    b, a = signal.butter(order, 3.0, fs=1.0 / TICK)
    zi = signal.lfilter_zi(b, a)
    for j in range(6):
        expected, _ = signal.lfilter(b, a, wrench[:, j], zi=zi * wrench[0, j])
        np.testing.assert_allclose(out[:, j], expected, atol=1e-12)


@given(order=st.sampled_from([1, 2]), cutoff=st.floats(1e-4, 0.4999))
def test_the_written_out_design_is_scipys_butterworth(order, cutoff):
    b, a = butterworth_low_pass(order, cutoff)
    b_ref, a_ref = signal.butter(order, 2.0 * cutoff)
    np.testing.assert_allclose(b, b_ref, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(a, a_ref, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(steady_state(b, a), signal.lfilter_zi(b_ref, a_ref), atol=1e-9)


@pytest.mark.parametrize("order", [1, 2])
def test_wrench_low_pass_is_minus_3_db_at_its_cutoff(order):
    low_pass = WrenchLowPass(2.0, TICK, order)
    t = np.arange(1000) * TICK
    out = np.array([low_pass(np.full(6, np.sin(2 * np.pi * 2.0 * t_k)))[0] for t_k in t])
    assert np.ptp(out[500:]) / 2.0 == pytest.approx(np.sqrt(0.5), rel=0.01)


def tick_for(model, strategy="interval", limits=LIMITS, **conditioning):
    return ControlTick(
        model,
        load_strategy(strategy),
        limits,
        leg_parameters(PLATFORM, RIG_TABLE_5),
        TICK,
        1.0,
        0.05,
        **conditioning,
    )


@pytest.mark.parametrize(
    "field, kwargs",
    [
        ("wrench_cutoff_hz", {"wrench_cutoff_hz": 50.0}),
        ("wrench_cutoff_hz", {"wrench_cutoff_hz": 0.0}),
        ("wrench_filter_order", {"wrench_cutoff_hz": 2.0, "wrench_filter_order": 3}),
        ("preload_rate_limit", {"preload_rate_limit": 0.0}),
        ("preload_deadband", {"preload_deadband": float("nan")}),
    ],
)
def test_bad_conditioning_arguments_raise_input_error(field, kwargs):
    with pytest.raises(InputError) as error:
        tick_for(None, **kwargs)
    assert error.value.field == field


def hold(tick, seconds=5.0, seed=0):
    """Hold home with the load cell's noise on a zero wrench; the commanded preloads and
    legs 1-6 under them, with the wrench as measured and as it is."""
    model = tick.model
    rng = np.random.default_rng(seed)
    desired = Desired(PLATFORM.home, ZERO, ZERO, 0.0)
    tick.start(LIMITS.initial, 0.0)
    preloads, measured, true, statuses = [], [], [], []
    quiet = model.affine(PLATFORM.home[None], ZERO[None], ZERO[None], ZERO[None])
    for k in range(round(seconds / TICK)):
        wrench = rng.uniform(-1.0, 1.0, 6) * NOISE
        out = tick(desired, Measurement(k * TICK, wrench, np.array([LIMITS.initial]), 0.0))
        p = out.solution.preload
        noisy = model.affine(PLATFORM.home[None], ZERO[None], ZERO[None], wrench[None])
        preloads.append(p[0])
        measured.append(noisy.a[0] + noisy.B[0] @ p)
        true.append(quiet.a[0] + quiet.B[0] @ p)
        statuses.append(out.solution.status)
    return np.array(preloads), np.array(measured), np.array(true), statuses


def test_conditioning_off_gives_the_strategys_preload_as_before():
    model = make_model("static", PLATFORM)
    plain = ControlTick(
        model,
        load_strategy("interval"),
        LIMITS,
        leg_parameters(PLATFORM, RIG_TABLE_5),
        TICK,
        1.0,
        0.05,
    )
    explicit = tick_for(
        model, wrench_cutoff_hz=None, preload_rate_limit=None, preload_deadband=None
    )
    np.testing.assert_array_equal(hold(plain)[0], hold(explicit)[0])


def test_holding_still_with_load_cell_noise_the_conditioned_preload_barely_moves():
    model = make_model("static", PLATFORM)
    raw, *_ = hold(tick_for(model))
    preloads, measured, true, statuses = hold(tick_for(model, **CONDITIONING))
    settled = slice(100, None)
    # The exact optimum chases the +-6 N noise (about 50 N peak to peak); conditioned, the
    # set-point moves by under 2 N once the filter has settled.
    assert np.ptp(raw[settled]) > 40.0
    assert np.ptp(preloads[settled]) < 2.0
    # Never under the backlash threshold: not with the wrench as measured, nor as it is.
    sigma = 1.0 if measured.sum() > 0 else -1.0
    assert np.min(sigma * measured) >= LIMITS.threshold
    assert np.min(sigma * true) >= LIMITS.threshold
    assert all(s in (Status.OPTIMAL, Status.SAFE) for s in statuses)


class ShiftedModel:
    """Legs 1-6 at 60 N plus the wrench's first component, leg 1 40 N less, each pulled
    into compression by half the (negative) preload: ``a = 60 + w_x - 40 e_1``,
    ``B = -0.5``; the optimum puts leg 1 on the safe zone's edge (95 N) at
    ``2 (w_x - 75)``, or -70 N, the redundant leg's least pull."""

    def affine(self, pose, twist, accel, wrench):
        a = 60.0 + np.repeat(wrench[:, :1], 6, axis=1)
        a[0, 0] -= 40.0
        return SimpleNamespace(a=a, B=np.full((1, 6, 1), -0.5))


def run_shifted(loads, **conditioning):
    tick = tick_for(ShiftedModel(), **conditioning)
    desired = Desired(ZERO, ZERO, ZERO, 0.0)
    tick.start(-100.0, 0.0)
    out = []
    for k, load in enumerate(loads):
        wrench = np.r_[load, np.zeros(5)]
        out.append(tick(desired, Measurement(k * TICK, wrench, np.array([-100.0]), 0.0)).solution)
    return out


def test_rate_limit_bounds_each_step_while_the_legs_stay_safe():
    # The load compresses the legs: the optimum relaxes from -150 N to -70 N at 40 N per
    # tick, and the rate-limited preload, pulling harder than needed, stays safe.
    loads = np.r_[np.zeros(5), np.linspace(0.0, 40.0, 3), np.full(100, 40.0)]
    plain = [s.preload[0] for s in run_shifted(loads)]
    limited = run_shifted(loads, preload_rate_limit=250.0)
    preload = np.array([s.preload[0] for s in limited])
    assert np.max(np.abs(np.diff(plain))) == pytest.approx(40.0)
    assert np.max(np.abs(np.diff(preload))) <= 250.0 * TICK + 1e-9
    assert all(s.margin >= -1e-9 for s in limited)
    assert preload[-1] == pytest.approx(plain[-1])


def test_safety_overrides_the_rate_limit_when_the_load_drops():
    # The load falls away in one tick: the legs need 80 N more pull at once, which the
    # rate limit would spread over 32 ticks; the conditioned preload is safe on that tick.
    loads = np.r_[np.full(150, 40.0), np.zeros(10)]
    plain = run_shifted(loads)
    limited = run_shifted(loads, preload_rate_limit=250.0, preload_deadband=15.0)
    assert all(s.margin >= -1e-9 for s in limited)
    assert limited[150].preload[0] == pytest.approx(plain[150].preload[0])
    assert limited[150].preload[0] - limited[149].preload[0] < -60.0


def synthetic_problem(weakest, previous):
    """Legs at 50 N but leg 1 at ``weakest``, pulled by half the preload; the optimum puts
    leg 1 on the safe zone's edge, ``f_bt + f_sm = 95 N``: ``2 (weakest - 95)``."""
    a = np.full(6, 50.0)
    a[0] = weakest
    return PreloadProblem(a, np.full((6, 1), -0.5), LIMITS, np.array([previous]), "compression")


def test_deadband_holds_inside_the_band_and_trails_by_it_outside():
    strategy = load_strategy("interval")
    # Optimum -170 N; the previous -180 N pulls harder and is safe, within the band: held.
    problem = synthetic_problem(10.0, -180.0)
    solution = strategy.solve(problem)
    assert solution.preload[0] == pytest.approx(-170.0)
    held = condition_preload(solution, problem, problem.previous, deadband=15.0)
    assert held.preload[0] == -180.0 and held.status is Status.SAFE
    assert held.extras["optimum"][0] == solution.preload[0]
    # Within the band but the previous would leave leg 1 short: it moves to the edge.
    problem = synthetic_problem(10.0, -160.0)
    solution = strategy.solve(problem)
    assert condition_preload(solution, problem, problem.previous, 15.0) is solution
    # The optimum relaxes to -70 N: the preload trails it by the band.
    problem = synthetic_problem(60.0, -180.0)
    solution = strategy.solve(problem)
    trailed = condition_preload(solution, problem, problem.previous, deadband=15.0)
    assert trailed.preload[0] == pytest.approx(solution.preload[0] - 15.0)
    assert trailed.margin >= 0.0


def test_conditioning_returns_the_strategys_answer_when_it_is_not_safe():
    limits = replace(LIMITS, max_force=300.0)
    a = np.full(6, 200.0)
    a[0] = -100.0  # leg 1 needs 390 N of pull, which puts legs 2-6 over the limit
    problem = PreloadProblem(a, np.full((6, 1), -0.5), limits, np.array([-150.0]), "compression")
    solution = load_strategy("interval").solve(problem)
    assert not solution.found
    assert condition_preload(solution, problem, np.array([-150.0]), 15.0, 2.5) is solution
