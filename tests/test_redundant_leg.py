import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from stewart_apc.control.redundant_leg import (
    STANDARD_GRAVITY,
    TABLE_5,
    TABLE_6,
    RedundantLegPlant,
    redundant_leg_matrices,
    redundant_leg_preload,
)
from stewart_apc.errors import InputError

LOSSLESS = replace(
    TABLE_5, motor_damping=0.0, piston_damping=0.0, msd_damping=0.0, gravity_along_leg=0.0
)


def redundant_leg_derivative(params, state, torque, x_s_ddot):
    """``zdot`` of Eqs. 19-20 (reduced), the right-hand side for a reference integrator."""
    a, b = redundant_leg_matrices(params)
    return a @ state + b @ np.array([torque, x_s_ddot, params.gravity_along_leg])


def reduced_energy(params, plant):
    """The invariant of the undamped reduced model: M_eq kinetic plus spring energy."""
    stretch = plant.x_b - plant.x_s
    return 0.5 * params.equivalent_mass * plant.v_b**2 + 0.5 * params.msd_stiffness * stretch**2


def test_table5_screw_is_about_90_percent_of_ideal():
    assert 1.0 / TABLE_5.lead == pytest.approx(2475.2, abs=0.1)
    assert TABLE_5.efficiency == pytest.approx(0.895, abs=5e-4)
    rotor = TABLE_5.efficiency * TABLE_5.motor_inertia / TABLE_5.lead**2
    assert TABLE_5.equivalent_mass == pytest.approx(TABLE_5.piston_mass + rotor, rel=1e-12)
    assert TABLE_5.equivalent_mass == pytest.approx(550.3, abs=0.1)


def test_table6_changes_only_what_table6_lists():
    changed = {
        f for f in TABLE_5.__dataclass_fields__ if getattr(TABLE_5, f) != getattr(TABLE_6, f)
    }
    assert changed == {
        "msd_stiffness",
        "msd_damping",
        "force_gain",
        "force_filter",
        "stiffness_estimate",
        "preload_limits",
    }


finite = st.floats(-1e3, 1e3, allow_nan=False)


@settings(max_examples=50, deadline=None)
@given(st.tuples(finite, finite, finite, finite), finite, finite)
def test_reduced_model_satisfies_eqs_19_and_20(z, torque, x_s_ddot):
    p = TABLE_5
    x_b, v_b, x_s, v_s = (v * 1e-3 for v in z)
    dz = redundant_leg_derivative(p, np.array([x_b, v_b, x_s, v_s]), torque * 1e-3, x_s_ddot)
    assert dz[0] == v_b and dz[2] == v_s and dz[3] == x_s_ddot
    theta_dot, theta_ddot = v_b / p.lead, dz[1] / p.lead
    screw_force = p.torque_to_force * (
        torque * 1e-3 - p.motor_inertia * theta_ddot - p.motor_damping * theta_dot
    )
    piston = (
        screw_force
        - p.msd_stiffness * (x_b - x_s)
        - p.msd_damping * (v_b - v_s)
        + p.piston_mass * p.gravity_along_leg
    )
    residual = p.piston_mass * dz[1] + p.piston_damping * v_b - piston
    assert abs(residual) <= 1e-9 * (abs(screw_force) + abs(piston) + 1.0)


def test_preload_is_eq21_with_piston_weight_against_inner_leg():
    # Inner-space leg, pushing up: the MSD piston's weight takes m_s g off the compression.
    f = redundant_leg_preload(TABLE_5, 2e-3, 0.01, 1e-3, 0.0, 2.0)
    assert f == pytest.approx(100e3 * 1e-3 + 5e3 * 0.01 - 1.0 * 2.0 - STANDARD_GRAVITY)


def test_zero_order_hold_matches_reference_integrator():
    p, dt, steps = TABLE_5, 1e-3, 300
    torque, x_s_ddot = 0.3, 0.5
    start = np.array([1e-3, -0.02, 2e-4, 0.01])
    plant = RedundantLegPlant(p, dt)
    plant.x_b, plant.v_b = start[:2]
    plant.impose(start[2], start[3], x_s_ddot)
    for _ in range(steps):
        plant.step(torque)
    ref = solve_ivp(
        lambda _t, z: redundant_leg_derivative(p, z, torque, x_s_ddot),
        (0.0, steps * dt),
        start,
        method="DOP853",
        rtol=1e-12,
        atol=1e-15,
    ).y[:, -1]
    got = np.array([plant.x_b, plant.v_b, plant.x_s, plant.v_s])
    np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-12)


def test_undamped_plant_conserves_kinetic_plus_spring_energy():
    plant = RedundantLegPlant(LOSSLESS, 1e-3)
    plant.x_b, plant.v_b = 1e-3, 0.05
    plant.impose(2e-4, 0.0, 0.0)
    start = reduced_energy(LOSSLESS, plant)
    energies = np.empty(20_000)
    kinetic = np.empty(20_000)
    for k in range(energies.size):
        plant.step(0.0)
        energies[k] = reduced_energy(LOSSLESS, plant)
        kinetic[k] = 0.5 * LOSSLESS.equivalent_mass * plant.v_b**2
    assert np.max(np.abs(energies / start - 1.0)) < 1e-10
    # Not a trivial rest state: the energy swings fully between the mass and the spring.
    assert np.min(kinetic) < 1e-3 * start and np.max(kinetic) > (1 - 1e-3) * start


def test_ideal_screw_conserves_rotor_piston_and_spring_energy():
    p = replace(LOSSLESS, torque_to_force=1.0 / LOSSLESS.lead)
    plant = RedundantLegPlant(p, 1e-3)
    plant.x_b, plant.v_b = -2e-3, 0.03

    def energy():
        rotor = 0.5 * p.motor_inertia * (plant.v_b / p.lead) ** 2
        return rotor + 0.5 * p.piston_mass * plant.v_b**2 + 0.5 * p.msd_stiffness * plant.x_b**2

    start = energy()
    for _ in range(10_000):
        plant.step(0.0)
        assert energy() == pytest.approx(start, rel=1e-10)


def test_damping_only_removes_energy():
    p = replace(TABLE_5, gravity_along_leg=0.0)
    plant = RedundantLegPlant(p, 1e-3)
    plant.x_b, plant.v_b = 1e-3, 0.05
    energies = [reduced_energy(p, plant)]
    for _ in range(2000):
        plant.step(0.0)
        energies.append(reduced_energy(p, plant))
    assert np.all(np.diff(energies) <= 0.0)
    assert energies[-1] < 1e-3 * energies[0]


def test_held_torque_settles_at_screw_force_plus_weights():
    p, torque = TABLE_5, 0.2
    plant = RedundantLegPlant(p, 5e-3)
    for _ in range(4000):
        plant.step(torque)
    weights = (p.piston_mass + p.msd_piston_mass) * p.gravity_along_leg
    assert plant.preload == pytest.approx(p.torque_to_force * torque + weights, rel=1e-9)


def test_imposed_piston_follows_its_held_acceleration_exactly():
    plant = RedundantLegPlant(TABLE_5, 1e-3)
    plant.impose(1e-3, 0.02, -0.3)
    for _ in range(10):
        plant.step(0.1)
    t = 10 * 1e-3
    assert plant.x_s == pytest.approx(1e-3 + 0.02 * t - 0.15 * t * t, rel=1e-12)
    assert plant.v_s == pytest.approx(0.02 - 0.3 * t, rel=1e-12)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("msd_stiffness", -100e3),
        ("msd_stiffness", 0.0),
        ("piston_mass", 0.0),
        ("motor_inertia", 0.0),
        ("msd_piston_mass", -1.0),
        ("msd_damping", -5e3),
        ("motor_damping", math.nan),
        ("lead", math.inf),
        ("torque_to_force", 3000.0),
        ("force_filter", 0.0),
        ("torque_limit", -2.0),
        ("preload_limits", (1000.0, 150.0)),
        ("preload_limits", (0.0, math.nan)),
    ],
)
def test_bad_parameters_raise_input_error_naming_the_field(field, value):
    with pytest.raises(InputError) as caught:
        replace(TABLE_5, **{field: value})
    assert caught.value.field == field


@pytest.mark.parametrize("dt", [0.05, 0.0, -1e-3, math.nan])
def test_time_step_too_coarse_or_invalid_is_refused(dt):
    with pytest.raises(InputError) as caught:
        RedundantLegPlant(TABLE_5, dt)
    assert caught.value.field == "dt"


def test_plant_is_deterministic():
    def run():
        plant = RedundantLegPlant(TABLE_5, 1e-3)
        plant.impose(0.0, 0.01, 0.2)
        out = []
        for k in range(500):
            plant.step(0.1 * math.sin(0.01 * k))
            out.append(plant.preload)
        return out

    assert run() == run()
