"""The preload problem and solution values (Eqs. 16-18) and the strategy registry."""

import dataclasses

import numpy as np
import pytest

from stewart_apc.dynamics.affine import AffineForces
from stewart_apc.dynamics.static import StaticModel
from stewart_apc.errors import InputError
from stewart_apc.preload.problem import PreloadProblem, Status
from stewart_apc.preload.registry import available_strategies, describe_strategies, load_strategy
from stewart_apc.preload.safe_zone import redundant_boxes, redundant_ranges, safe_margin


@pytest.fixture
def affine(upper):
    return StaticModel(upper).affine(upper.home, wrench=np.array([200.0, 0, 0, 0, 0, 0]))


def test_from_affine_takes_one_sample_of_the_model(upper, affine):
    problem = PreloadProblem.from_affine(affine, upper.limits)
    assert problem.a.shape == (6,) and problem.B.shape == (6, 1) and problem.m == 1
    assert problem.patterns == (1.0, -1.0)
    np.testing.assert_allclose(problem.leg_forces([300.0]), affine.leg_forces([300.0])[0])
    np.testing.assert_array_equal(problem.start, [upper.limits.initial])


def test_from_affine_refuses_a_batch(upper):
    batch = StaticModel(upper).affine(np.stack([upper.home, upper.home]))
    with pytest.raises(InputError, match="affine_sample"):
        PreloadProblem.from_affine(batch, upper.limits)


def test_problem_arrays_are_read_only(upper, affine):
    problem = PreloadProblem.from_affine(affine, upper.limits, previous=np.array([100.0]))
    with pytest.raises(ValueError):
        problem.a[0] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        problem.sign = "tension"


@pytest.mark.parametrize(
    ("field", "change"),
    [
        ("a", {"a": np.array([1.0, 2, np.nan, 4, 5, 6])}),
        ("a", {"a": np.ones(5)}),
        ("B", {"B": np.ones((6, 1)) * np.inf}),
        ("B", {"B": np.ones(6)}),
        ("B", {"B": np.ones((6, 0))}),
        ("previous", {"previous": np.ones(2)}),
        ("previous", {"previous": np.array([np.nan])}),
        ("sign", {"sign": "mixed"}),
        ("step_limit", {"step_limit": "yes"}),
    ],
)
def test_bad_problem_input_names_the_field(upper, field, change):
    kwargs = {"a": np.ones(6), "B": np.ones((6, 1)), "limits": upper.limits} | change
    with pytest.raises(InputError) as err:
        PreloadProblem(**kwargs)
    assert err.value.field == field


@pytest.mark.parametrize(
    ("field", "change"),
    [
        ("limits.threshold", {"threshold": 5000.0}),
        ("limits.margin", {"margin": 1990.0}),
        ("limits.redundant_min", {"redundant_min": 5000.0}),
        ("limits.redundant_sign", {"redundant_sign": "sideways"}),
        ("limits.step", {"step": 0.0}),
        ("limits.resolution", {"resolution": float("nan")}),
    ],
)
def test_contradictory_limits_are_refused(upper, field, change):
    limits = dataclasses.replace(upper.limits, **change)
    with pytest.raises(InputError) as err:
        PreloadProblem(np.ones(6), np.ones((6, 1)), limits)
    assert err.value.field == field


def test_redundant_ranges_follow_the_allowed_sign(upper):
    lim = upper.limits
    assert redundant_ranges(lim) == ((-4000.0, -70.0), (70.0, 4000.0))
    push = dataclasses.replace(lim, redundant_sign="compression")
    assert redundant_ranges(push) == ((70.0, 4000.0),)
    pull = dataclasses.replace(lim, redundant_sign="tension")
    assert redundant_ranges(pull) == ((-4000.0, -70.0),)


def test_two_redundant_legs_of_either_sign_give_four_sign_boxes(upper):
    problem = PreloadProblem(np.ones(6), np.ones((6, 2)), upper.limits)
    boxes = redundant_boxes(problem, window=False)
    assert len(boxes) == 4
    windowed = redundant_boxes(
        dataclasses.replace(problem, previous=np.array([100.0, -100.0])), window=True
    )
    assert len(windowed) == 1
    np.testing.assert_allclose(windowed[0][0], [80.0, -120.0])
    np.testing.assert_allclose(windowed[0][1], [120.0, -80.0])


def test_margin_is_distance_to_the_safe_zone_edge(upper):
    problem = PreloadProblem(np.ones(6), np.ones((6, 1)), upper.limits)
    # Safe zone is [80, 3990] N in magnitude under one sign.
    assert safe_margin([100.0, 200, 300, 400, 500, 600], problem) == pytest.approx(20.0)
    assert safe_margin([-100.0, -200, -300, -400, -500, -3980], problem) == pytest.approx(10.0)
    assert safe_margin([100.0, 200, 300, 400, 500, 60], problem) == pytest.approx(-20.0)
    assert safe_margin([100.0, -200, 300, 400, 500, 600], problem) < -200.0
    compression_only = dataclasses.replace(problem, sign="compression")
    assert safe_margin([-100.0] * 6, compression_only) == pytest.approx(-180.0)


def test_solution_reports_cost_of_eq16_and_violation_only_when_infeasible(upper):
    problem = PreloadProblem(np.full(6, -200.0), np.full((6, 1), 0.5), upper.limits)
    ok = problem.solution(np.array([600.0]), Status.OPTIMAL, "test", 0.0)
    np.testing.assert_allclose(ok.leg_forces, np.full(6, 100.0))
    assert ok.cost == pytest.approx(np.sqrt(6 * 100.0**2 + 600.0**2))
    assert ok.margin == pytest.approx(20.0) and ok.violation_N == 0.0 and ok.found
    bad = problem.solution(np.array([500.0]), Status.INFEASIBLE, "test", 0.0)
    assert bad.violation_N == pytest.approx(30.0) and not bad.found


def test_first_party_strategies_are_registered():
    assert {"incremental", "interval", "qp", "lp"} <= set(available_strategies())
    info = {s.name: s for s in describe_strategies()}
    assert info["interval"].distribution == "stewart-apc"
    assert info["qp"].summary


def test_unknown_strategy_lists_the_installed_ones():
    with pytest.raises(InputError, match="interval") as err:
        load_strategy("simplex-annealing")
    assert err.value.field == "strategy"


def test_unknown_strategy_option_is_an_input_error():
    with pytest.raises(InputError) as err:
        load_strategy("interval", colour="red")
    assert err.value.field == "strategy_option"


def test_affine_contract_round_trips_through_the_problem(upper):
    a = np.arange(6.0)
    B = np.arange(12.0).reshape(6, 2)
    sample = AffineForces(a=a[None], B=B[None])
    problem = PreloadProblem.from_affine(sample, upper.limits, previous=np.array([1.0, 2.0]))
    np.testing.assert_allclose(problem.leg_forces([1.0, 2.0]), a + B @ [1.0, 2.0])
