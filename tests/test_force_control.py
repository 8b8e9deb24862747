import math
from dataclasses import replace

import numpy as np
import pytest
from scipy import signal
from scipy.optimize import brentq

from stewart_apc.control.force_control import (
    ForceController,
    PositionPid,
    RedundantLegLoop,
    closed_loop_matrices,
    loop_poles,
)
from stewart_apc.control.redundant_leg import TABLE_5, TABLE_6, RedundantLegPlant
from stewart_apc.errors import InputError

TICK = 0.01
SHEAR = 2.0 * math.pi * 0.1


def still(_t):
    return 0.0, 0.0, 0.0


def run(params, desired, ticks, initial=100.0, leg=still, feedforward=True):
    """Closed loop with an ideal load cell; returns the preload at the end of each tick and
    the desired preload it was chasing."""
    loop = RedundantLegLoop(params, initial_preload=initial)
    f = initial
    out, want = np.empty(ticks), np.empty(ticks)
    for k in range(ticks):
        t = k * TICK
        x_s, v_s, a_s = leg(t)
        want[k] = desired(t)
        f = loop.step(want[k], x_s if feedforward else 0.0, x_s, v_s, a_s, f)
        out[k] = f
    return out, want


def minus_3db(magnitude, hi):
    return brentq(lambda w: magnitude(w) ** 2 - 0.5, 1e-2, hi)


def ideal_inner_loop_transfer(params):
    """Eq. 22 by Tustin closed around ``f[k+1] = k dx_d[k]`` (perfect position loop)."""
    tau, k, k_hat = params.force_filter, params.msd_stiffness, params.stiffness_estimate
    p = (2 * tau - TICK) / (2 * tau + TICK)
    g = TICK / (2 * tau + TICK)
    h = params.force_gain * TICK / (2 * k_hat)
    num = k * h * g * np.polymul([1, 1], [1, 1])
    den = np.polymul(np.polymul([1, -1], [1, -p]), [1, 0])
    return signal.dlti(num, np.polyadd(den, num), dt=TICK)


def test_ideal_inner_loop_matches_discretised_eq22_and_its_bandwidth():
    p = TABLE_5
    controller = ForceController(p, TICK)
    f, response = 0.0, [0.0]
    for _ in range(300):
        f = p.msd_stiffness * controller.update(1.0, f, 0.0)
        response.append(f)
    transfer = ideal_inner_loop_transfer(p)
    np.testing.assert_allclose(response, signal.dstep(transfer, n=301)[1][0].ravel(), atol=1e-12)

    def discrete(w):
        return abs(transfer.freqresp([w * TICK])[1][0])

    def continuous(w):
        k_i = p.force_gain
        return abs(k_i / (k_i - p.force_filter * w * w + 1j * w))

    w_d = minus_3db(discrete, 300.0)
    # Sampling and the one-tick measurement delay cost bandwidth; the order is kept.
    assert w_d == pytest.approx(minus_3db(continuous, 300.0), rel=0.15)
    # The simulated controller meets the analytic -3 dB point.
    controller = ForceController(p, TICK)
    f, out = 0.0, []
    ticks = np.arange(4000)
    for k in ticks:
        f = p.msd_stiffness * controller.update(math.sin(w_d * k * TICK), f, 0.0)
        out.append(f)
    tail = slice(2000, None)
    basis = np.column_stack([np.sin(w_d * (ticks + 1) * TICK), np.cos(w_d * (ticks + 1) * TICK)])
    fit = np.linalg.lstsq(basis[tail], np.array(out)[tail], rcond=None)[0]
    assert np.hypot(*fit) == pytest.approx(1.0 / math.sqrt(2.0), rel=1e-3)


def test_full_loop_follows_its_linearised_discrete_model():
    p = replace(TABLE_5, gravity_along_leg=0.0)
    a, b, c = closed_loop_matrices(p, TICK, 10)
    state = np.zeros(8)
    predicted = []
    for _ in range(400):
        state = a @ state + b * 50.0
        predicted.append(c @ state)
    simulated, _ = run(p, lambda _t: 50.0, 400, initial=0.0)
    np.testing.assert_allclose(simulated, predicted, rtol=1e-9, atol=1e-9)


def full_loop_magnitude(params):
    a, b, c = closed_loop_matrices(replace(params, gravity_along_leg=0.0), TICK, 10)

    def magnitude(w):
        z = np.exp(1j * w * TICK)
        return abs(c @ np.linalg.solve(z * np.eye(8) - a, b))

    return magnitude


def test_full_loop_bandwidth_matches_ideal_inner_loop_for_a_pure_spring():
    p = replace(TABLE_5, msd_damping=0.0)
    full = full_loop_magnitude(p)

    def ideal(w):
        return abs(ideal_inner_loop_transfer(p).freqresp([w * TICK])[1][0])

    assert full(1e-6) == pytest.approx(1.0, abs=1e-9)
    assert minus_3db(full, 300.0) == pytest.approx(minus_3db(ideal, 300.0), rel=0.05)


def test_msd_damping_lowers_the_force_bandwidth_as_analysed():
    # With f = (k + c s) dx the loop is K_i (1 + s c/k) / (tau s^2 + (1 + K_i c/k) s + K_i):
    # the damper moves the slow pole in faster than its zero helps ("a high c ... decreases
    # the bandwidth").
    p = TABLE_5
    lead = p.msd_damping / p.msd_stiffness

    def continuous(w):
        s, k_i = 1j * w, p.force_gain
        return abs(k_i * (1 + lead * s) / (p.force_filter * s * s + (1 + k_i * lead) * s + k_i))

    damped = minus_3db(full_loop_magnitude(p), 300.0)
    undamped = minus_3db(full_loop_magnitude(replace(p, msd_damping=0.0)), 300.0)
    assert damped < 0.8 * undamped
    assert damped == pytest.approx(minus_3db(continuous, 300.0), rel=0.15)


def test_step_in_desired_preload_settles_with_zero_error():
    out, want = run(TABLE_5, lambda _t: 1000.0, 500)
    assert np.max(out) < 1000.0 + 1.0
    assert abs(want[-1] - out[-1]) < 1e-3


def test_ramp_error_is_slope_over_force_gain():
    slope = 400.0
    out, want = run(TABLE_5, lambda t: 100.0 + slope * min(t, 3.0), 400)
    # want[k] is chased during tick k; out[k] is reached at its end.
    lag = want[100:300] + slope * TICK - out[100:300]
    np.testing.assert_allclose(lag, slope / TABLE_5.force_gain, rtol=0.01)
    assert abs(want[-1] - out[-1]) < 0.1


def test_preload_limit_saturates_without_winding_up():
    out, _ = run(TABLE_5, lambda t: 6000.0 if t < 3.0 else 1000.0, 800)
    upper = TABLE_5.preload_limits[1]
    assert np.max(out) <= upper
    # The clamp holds the commanded spring force; the MSD piston's weight comes on top.
    weight = TABLE_5.msd_piston_mass * TABLE_5.gravity_along_leg
    assert out[299] == pytest.approx(upper + weight, abs=2.0)
    # Back from the clamp at once and with no undershoot: nothing was stored past it.
    assert out[320] < 0.9 * upper
    assert np.min(out[300:]) > 1000.0 - 1.0
    assert abs(out[-1] - 1000.0) < 0.1


def test_torque_saturation_does_not_blow_up_the_position_step():
    p = replace(TABLE_5, torque_limit=0.5, gravity_along_leg=0.0)
    plant, pid = RedundantLegPlant(p, 1e-3), PositionPid(p, 1e-3)
    target = 3e-3
    x, torque = np.empty(5000), np.empty(5000)
    for k in range(5000):
        torque[k] = pid.update(target / p.lead, plant.angle)
        plant.step(torque[k])
        x[k] = plant.x_b
    assert np.max(np.abs(torque)) <= p.torque_limit
    assert np.sum(torque == p.torque_limit) > 50
    assert np.max(x) < 1.1 * target
    assert x[-1] == pytest.approx(target, rel=1e-3)


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"force_gain": 100.0}, "force gains (K_i, tau, k_hat)"),
        ({"stiffness_estimate": 5e3}, "force gains (K_i, tau, k_hat)"),
        ({"position_kp": 50.0}, "position gains (kp, ki, kd)"),
        ({"position_kd": 0.3}, "position gains (kp, ki, kd)"),
    ],
)
def test_unstable_gains_are_refused_before_running(change, field):
    params = replace(TABLE_5, **change)
    inner, outer = loop_poles(params, TICK, 10)
    assert max(np.max(np.abs(inner)), np.max(np.abs(outer))) >= 1.0
    with pytest.raises(InputError) as caught:
        RedundantLegLoop(params)
    assert caught.value.field == field


@pytest.mark.parametrize("params", [TABLE_5, TABLE_6], ids=["table5", "table6"])
def test_paper_gains_are_stable(params):
    inner, outer = loop_poles(params, TICK, 10)
    assert np.max(np.abs(inner)) < 1.0 and np.max(np.abs(outer)) < 1.0


@pytest.mark.parametrize(
    ("field", "kwargs"),
    [
        ("tick", {"tick": 0.0}),
        ("inner_steps", {"inner_steps": 0}),
        ("initial_preload", {"initial_preload": math.nan}),
    ],
)
def test_bad_loop_arguments_raise_input_error(field, kwargs):
    with pytest.raises(InputError) as caught:
        RedundantLegLoop(TABLE_5, **kwargs)
    assert caught.value.field == field


def test_starts_at_rest_at_the_initial_preload():
    out, _ = run(TABLE_5, lambda _t: 100.0, 100)
    np.testing.assert_allclose(out, 100.0, atol=1e-9)


def shear_leg(amplitude):
    def leg(t):
        s, c = math.sin(SHEAR * t), math.cos(SHEAR * t)
        return amplitude * s, amplitude * SHEAR * c, -amplitude * SHEAR**2 * s

    return leg


def test_length_feedforward_cancels_the_platform_motion():
    def hold(_t):
        return 500.0

    with_ff, _ = run(TABLE_5, hold, 3000, initial=500.0, leg=shear_leg(3e-3))
    without, _ = run(TABLE_5, hold, 3000, initial=500.0, leg=shear_leg(3e-3), feedforward=False)
    assert np.max(np.abs(with_ff[1000:] - 500.0)) < 1.0
    assert np.max(np.abs(without[1000:] - 500.0)) > 10.0


def test_table5_tracks_x_shear_like_preload_within_the_papers_45_newtons():
    def preload(t):
        return 650.0 - 550.0 * math.cos(SHEAR * t)

    out, want = run(TABLE_5, preload, 4000, leg=shear_leg(3e-3))
    error = want[1000:] - np.concatenate([[100.0], out])[1000:-1]
    steepest = 550.0 * SHEAR
    assert np.max(np.abs(error)) == pytest.approx(steepest / TABLE_5.force_gain, rel=0.05)
    assert np.max(np.abs(error)) < 45.0


def test_table6_loop_tracks_a_step_inside_the_shock_absorber_range():
    out, _ = run(TABLE_6, lambda _t: 800.0, 1500, initial=150.0)
    assert np.max(out) < 800.0 + 1.0
    assert abs(out[-1] - 800.0) < 0.1


def test_loop_is_deterministic():
    def once():
        return run(TABLE_5, lambda t: 650.0 - 550.0 * math.cos(SHEAR * t), 500)[0]

    np.testing.assert_array_equal(once(), once())
