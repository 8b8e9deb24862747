"""The predictive strategy: Eq. 16 over a previewed horizon with the force loop modelled."""

import dataclasses

import numpy as np
import pytest

from stewart_apc.control.force_control import closed_loop_matrices
from stewart_apc.control.forecast import WrenchForecast
from stewart_apc.control.redundant_leg import leg_parameters
from stewart_apc.dynamics.static import StaticModel
from stewart_apc.errors import InputError
from stewart_apc.model.platform_files import load_platform
from stewart_apc.model.trajectories import OPTIMISATION_CASES
from stewart_apc.preload.problem import PreloadPreview, PreloadProblem, Status
from stewart_apc.preload.registry import load_strategy
from stewart_apc.sim.force_tracking import simulate_force_tracking

UPPER = load_platform("paper-upper")
MODEL = StaticModel(UPPER)


def tick(wrench, previous=None, **options):
    affine = MODEL.affine(UPPER.home, wrench=np.asarray(wrench, dtype=float))
    return PreloadProblem.from_affine(affine, UPPER.limits, previous=previous, **options)


def steady_preview(problem, ticks):
    return PreloadPreview(np.tile(problem.a, (ticks, 1)), np.tile(problem.B, (ticks, 1, 1)))


def test_a_constant_forecast_at_rest_keeps_the_myopic_optimum():
    # With the leg at rest at the optimum and the load not changing, nothing is gained by
    # moving: the plan's first command is Eq. 16's optimum for this tick.
    first = tick([200.0, 0, 0, 0, 0, 0])
    optimum = load_strategy("qp").solve(first)
    problem = dataclasses.replace(first, previous=optimum.preload)
    problem = dataclasses.replace(problem, preview=steady_preview(problem, 29))
    loop = closed_loop_matrices(leg_parameters(UPPER), 0.01, 10)
    for options in ({}, {"loop": loop}):
        planned = load_strategy("predictive", **options).solve(problem)
        assert planned.status is Status.OPTIMAL
        np.testing.assert_allclose(planned.preload, optimum.preload, atol=0.5)


def test_a_rising_forecast_raises_the_preload_before_the_load_arrives():
    # The load arrives two ticks ahead: through the loop's lag only a command now gets there.
    now = tick([100.0, 0, 0, 0, 0, 0])
    rest = load_strategy("qp").solve(now).preload
    later = tick([400.0, 0, 0, 0, 0, 0])
    preview = PreloadPreview(
        np.vstack([now.a, np.tile(later.a, (28, 1))]),
        np.tile(now.B, (29, 1, 1)),
    )
    problem = dataclasses.replace(now, previous=rest, preview=preview)
    planned = load_strategy("predictive").solve(problem)
    assert planned.found
    assert planned.preload[0] > rest[0] + 1.0


def test_the_step_limit_holds_along_the_plan():
    first = tick([400.0, 0, 0, 0, 0, 0])
    problem = dataclasses.replace(
        first, previous=np.array([100.0]), step_limit=True, preview=steady_preview(first, 29)
    )
    planned = load_strategy("predictive").solve(problem)
    assert abs(planned.preload[0] - 100.0) <= UPPER.limits.step + 1e-6


def test_preview_of_the_wrong_width_names_the_field():
    problem = tick([0.0] * 6)
    with pytest.raises(InputError) as err:
        dataclasses.replace(problem, preview=PreloadPreview(np.zeros((3, 6)), np.zeros((3, 6, 2))))
    assert err.value.field == "preview.B"
    with pytest.raises(InputError) as err:
        PreloadPreview(np.zeros((3, 5)), np.zeros((3, 5, 1)))
    assert err.value.field == "preview.a"


@pytest.mark.parametrize(
    ("options", "field"),
    [
        ({"horizon": 0}, "horizon"),
        ({"time_constant": -1.0}, "time_constant"),
        ({"smoothing": float("nan")}, "smoothing"),
        ({"loop": (np.eye(1) * 0.5, np.array([0.1]), np.array([1.0]))}, "loop"),
    ],
)
def test_bad_options_name_the_field(options, field):
    with pytest.raises(InputError) as err:
        load_strategy("predictive", **options)
    assert err.value.field == field


def test_only_the_predictive_strategy_asks_for_a_preview():
    assert load_strategy("predictive", horizon=12).preview_length() == 11
    assert load_strategy("interval").preview_length() == 0


def test_predictive_at_5n_margin_keeps_tracked_legs_above_fbt_where_interval_does_not():
    # x-shear at 10x speed: the force loop's lag takes the myopic optimum's legs below f_bt.
    limits = dataclasses.replace(UPPER.limits, margin=5.0, threshold=80.0)
    platform = dataclasses.replace(UPPER, limits=limits)
    case = OPTIMISATION_CASES["shear-x"].scaled(0.1)
    loop = closed_loop_matrices(leg_parameters(platform), 0.01, 10)

    def ticks_below(strategy):
        run = simulate_force_tracking(platform, case, strategy)
        return int(np.sum(np.any(run.leg_forces < limits.threshold, axis=1)))

    assert ticks_below(load_strategy("predictive", loop=loop)) == 0
    assert ticks_below(load_strategy("interval")) > 0


def test_the_rig_forecasts_the_wrench_from_the_last_cycle_shifted_to_the_measurement():
    period, length, end = 10, 4, 35
    forecast = WrenchForecast(length, period, end)
    wrench = [np.full(6, np.sin(2 * np.pi * k / period)) + 0.01 * k for k in range(end + 3)]
    # Before a whole cycle has been recorded: the current wrench held.
    np.testing.assert_array_equal(forecast(0, wrench[0]), np.tile(wrench[0], (length, 1)))
    for k in range(1, 20):
        ahead = forecast(k, wrench[k])
    # w(k + j - P) + w(k) - w(k - P), for k = 19: the drift of 0.01 N per tick carried on.
    expected = [wrench[19 + j - period] + wrench[19] - wrench[19 - period] for j in (1, 2, 3, 4)]
    np.testing.assert_allclose(ahead, expected)
    for k in range(20, 33):
        ahead = forecast(k, wrench[k])
    # Ticks past the end of the load case take the forecast of the end (the pose is held).
    np.testing.assert_allclose(ahead[2], ahead[3])
    np.testing.assert_allclose(ahead[2], wrench[end - period] + wrench[32] - wrench[32 - period])
    # From the end on, the wrench is held.
    np.testing.assert_array_equal(forecast(end, wrench[end]), np.tile(wrench[end], (length, 1)))
    with pytest.raises(InputError) as err:
        WrenchForecast(0, period, end)
    assert err.value.field == "length"
