"""Section 4.3, Fig. 12: the redundant leg tracks the optimiser's preload."""

import json

import numpy as np
import pytest

from stewart_apc.cli import main
from stewart_apc.control.redundant_leg import leg_parameters
from stewart_apc.model.trajectories import OPTIMISATION_CASES
from stewart_apc.preload.registry import load_strategy
from stewart_apc.sim.force_tracking import simulate_force_tracking


@pytest.fixture(scope="module")
def run(upper):
    return simulate_force_tracking(
        upper, OPTIMISATION_CASES["shear-x"], load_strategy("incremental")
    )


def test_error_on_the_search_ramp_is_slope_over_integral_gain(upper, run):
    """On the incremental search's linear descent (d per tick) the Eq. 22 loop lags by
    slope / K_i: a type-1 loop's steady ramp error."""
    d = upper.limits.resolution
    falling = np.isclose(np.diff(run.f_7d), -d)
    # Ticks that have descended by exactly d for the last 50 ticks: the loop is in its
    # steady ramp response there.
    settled = np.convolve(falling, np.ones(50), "valid") == 50
    ticks = np.nonzero(settled)[0] + 50
    assert len(ticks) > 100
    slope = d / (run.t[1] - run.t[0])
    expected = slope / leg_parameters(upper).force_gain
    assert np.median(run.error[ticks]) == pytest.approx(expected, rel=0.15)


def test_fig12_error_is_near_the_papers_and_below_what_legs_tolerate(upper, run):
    s = run.summary()
    assert 30 < s["max_error_N"] < 70  # paper: about 45 N
    assert s["max_leg_error_N"] < 2 * upper.limits.margin  # paper: about 8 N
    # The legs' share of the error is the preload ratio times the error (Eq. 15).
    assert s["max_leg_error_N"] <= s["max_error_N"] * 0.5


def test_gravity_along_the_leg_follows_the_platform(upper, inner):
    assert leg_parameters(upper).gravity_along_leg == pytest.approx(9.81)
    assert leg_parameters(inner).gravity_along_leg == pytest.approx(-9.81)


def test_cli_json(capsys):
    assert (
        main(
            [
                "simulate",
                "force-control",
                "--platform",
                "paper-upper",
                "--case",
                "shear-x",
                "--json",
            ]
        )
        == 0
    )
    data = json.loads(capsys.readouterr().out)
    assert {"max_error_N", "rms_error_N", "max_leg_error_N"} <= set(data)
    assert data["rms_error_N"] < data["max_error_N"]
