"""The paper's and the static model against the exact multibody, slow and fast."""

import pytest

from stewart_apc.dynamics.differences import model_differences
from stewart_apc.model.trajectories import OPTIMISATION_CASES

CASES = ["shear-x", "bending-x", "torsion-z"]


@pytest.mark.parametrize("case", CASES)
def test_at_the_papers_speed_statics_is_exact_and_the_paper_misses_the_piston_weight(upper, case):
    d = model_differences(upper, OPTIMISATION_CASES[case], samples=200)
    assert d.max_N["static"] < 0.5
    piston_weight = upper.leg.piston_mass * 9.81
    assert 0.1 * piston_weight < d.max_N["paper"] < piston_weight


@pytest.mark.parametrize("case", ["bending-x", "torsion-z"])
def test_at_five_hertz_the_papers_leg_model_carries_most_of_the_inertia(upper, case):
    d = model_differences(upper, OPTIMISATION_CASES[case].scaled(0.02), samples=200)
    assert d.max_N["static"] > 100
    assert d.max_N["paper"] < 0.3 * d.max_N["static"]
