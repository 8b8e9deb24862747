"""The experiment's calibration on Table 7's APC column: the committed fit reproduces its own
residuals, its file is validated, and without backlash the dead mass tracks as APC does."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from stewart_apc.errors import InputError
from stewart_apc.model.platform_files import load_platform
from stewart_apc.model.trajectories import EXPERIMENT_CASES
from stewart_apc.sim.experiment.calibration import (
    CASES,
    PARAMETERS,
    calibration_path,
    log_residuals,
    paper_apc,
    reproduce,
    with_parameters,
)
from stewart_apc.sim.experiment.calibration_figures import (
    comparison_chart,
    mechanism_chart,
    tornado_chart,
)
from stewart_apc.sim.experiment.calibration_file import (
    load_calibration,
    read_calibration_table,
    save_calibration,
)
from stewart_apc.sim.experiment.calibration_jobs import Job, process_pool, run_jobs
from stewart_apc.sim.experiment.calibration_search import calibrate
from stewart_apc.sim.experiment.settings import ExperimentSettings
from stewart_apc.sim.experiment.table7 import TABLE_7

# The runs are chaotic in their last digits: the same file on another machine (another
# libm, another SIMD width under fastmath) may move each RMS error by a few parts in a
# thousand. 2 % in ln(ours / paper) is ten times that and a tenth of the smallest change a
# parameter's standard error allows.
REPRODUCE_TOLERANCE = 0.02
# Without a gap, dead mass and APC differ only in the redundant leg's force and the leg
# loads: their errors on each case's loaded axis agree within 10 %; in compression z, where
# the optimiser's preload follows the specimen's load most, within 30 %, the redundant
# leg's force moving the platform against the fitted outer loop's 2 1/s (with a 10 1/s loop
# the two agree within 6 %).
NO_BACKLASH_TOLERANCE = 0.10
NO_BACKLASH_COMPRESSION_TOLERANCE = 0.30


@pytest.fixture(scope="module")
def platform():
    return load_platform("paper-upper")


@pytest.fixture(scope="module")
def calibration():
    return load_calibration("paper-upper")


@pytest.mark.slow
def test_calibration_reproduces_its_own_residuals(platform, calibration):
    # In this process: a pool's workers would each import the simulation and load (on a
    # fresh clone, compile) its kernels, doubling the runs' own CPU; the pool is the slow
    # no-backlash test's.
    ours, residuals = reproduce(calibration, platform)
    np.testing.assert_allclose(residuals, calibration.residuals, atol=REPRODUCE_TOLERANCE)
    np.testing.assert_allclose(np.log(ours / paper_apc()), residuals, atol=1e-9)


def test_calibration_file_holds_values_inside_their_ranges_and_the_paper_column(calibration):
    table = read_calibration_table(calibration_path("paper-upper"))
    for p in PARAMETERS:
        entry = table["parameters"][p.name]
        assert (entry["low"], entry["high"]) == (p.low, p.high)
        assert p.low <= entry["value"] <= p.high
    for case in CASES:
        assert table["residuals"][case]["paper"] == list(TABLE_7[case][2])
    assert calibration.pose_measurement in ("actual", "encoders")
    assert table["alternative"]["pose_measurement"] != calibration.pose_measurement
    assert table["alternative"]["cost"] >= calibration.cost


@pytest.mark.slow
def test_without_backlash_the_dead_mass_tracks_as_apc(platform, calibration):
    # Gap zero and a linear contact (Hertz's law has no stiffness at zero load, a lost
    # motion of its own); ten times the paper's speed keeps the test short.
    base = calibration.settings()
    settings = replace(base, leg=replace(base.leg, backlash=0.0, hertz_load=0.0))
    jobs = [Job(c, m, settings, 0.1) for c in CASES for m in ("dmp", "apc")]
    with process_pool(2) as pool:
        results = run_jobs(platform, jobs, pool)
    for k, case in enumerate(CASES):
        dmp, apc = results[2 * k], results[2 * k + 1]
        axis = EXPERIMENT_CASES[case].axis
        m = calibration.pose_measurement
        tolerance = (
            NO_BACKLASH_COMPRESSION_TOLERANCE if case == "compression-z" else NO_BACKLASH_TOLERANCE
        )
        assert dmp.rms(m)[axis] == pytest.approx(apc.rms(m)[axis], rel=tolerance)
    compression = results[2 * CASES.index("compression-z")]
    assert compression.sign_changes > 0  # the dead-mass legs did cross zero load


def test_parameters_reach_the_settings_with_their_integral_gains():
    values = {"linear_noise": 1.2, "ripple_torque": 0.03, "velocity_kp": 0.05, "position_kp": 25.0}
    settings = with_parameters(ExperimentSettings(), values)
    assert settings.leg.linear_noise == pytest.approx(1.2e-6)
    assert settings.leg.ripple_torque == 0.03
    assert settings.servo.velocity_ki == pytest.approx(200.0 * 0.05)
    assert settings.servo.position_ki == pytest.approx((25.0 / 2.5) ** 2)
    with pytest.raises(InputError, match="unknown"):
        with_parameters(ExperimentSettings(), {"gain": 1.0})


def test_a_refused_run_costs_the_unstable_residual():
    from stewart_apc.sim.experiment.calibration import UNSTABLE_RESIDUAL
    from stewart_apc.sim.experiment.calibration_jobs import CaseResult

    nan = (float("nan"),) * 6
    results = [
        CaseResult(c, "apc", nan, nan, float("nan"), 0, 0, float("nan"), False) for c in CASES
    ]
    assert np.all(log_residuals(results, "encoders") == UNSTABLE_RESIDUAL)


def test_calibration_round_trips_and_bad_files_name_the_field(tmp_path, calibration):
    path = save_calibration(calibration, tmp_path / "cal.toml")
    again = load_calibration(path)
    assert again.values == calibration.values
    np.testing.assert_allclose(again.residuals, calibration.residuals, atol=1e-4)
    text = path.read_text().replace('pose_measurement = "', 'pose_measurement = "laser', 1)
    (tmp_path / "bad.toml").write_text(text)
    with pytest.raises(InputError) as err:
        load_calibration(tmp_path / "bad.toml")
    assert "pose_measurement" in err.value.field
    with pytest.raises(InputError, match="no such calibration file"):
        load_calibration(tmp_path / "none.toml")


def test_figures_draw_from_the_committed_file(tmp_path):
    table = read_calibration_table(calibration_path("paper-upper"))
    for draw, name in ((comparison_chart, "fig16.png"), (tornado_chart, "tornado.png")):
        path = draw(table, tmp_path / name)
        assert path.stat().st_size > 20_000


def test_prediction_ratios_are_the_stored_errors_on_the_loaded_axis():
    table = read_calibration_table(calibration_path("paper-upper"))
    for case, p in table["prediction"].items():
        axis = EXPERIMENT_CASES[case].axis
        assert p["ratio"] == pytest.approx(p["dmp"][axis] / p["apc"][axis], rel=1e-3)
        _, dmp, apc = TABLE_7[case]
        assert p["paper_ratio"] == pytest.approx(dmp[axis] / apc[axis], rel=1e-3)


@pytest.mark.slow
def test_a_reduced_calibration_fits_inside_its_ranges_and_reproduces(platform, tmp_path):
    # Two unknowns free, three held, one pose hypothesis, a fiftieth of the protocol: the
    # search's every step, in seconds.
    held = {"linear_noise": 1.0, "ripple_torque": 0.04, "velocity_kp": 0.03}
    cal = calibrate(
        platform,
        design=3,
        refine=2,
        workers=1,
        duration_scale=0.02,
        fixed=held,
        measurements=("encoders",),
        mechanism="friction",
    )
    assert cal.mechanism == "friction" and set(cal.held) == set(held)
    assert 3 <= cal.evaluations <= 3 + 2 + 3  # the design, the refinement, one Jacobian
    for p in PARAMETERS:
        value = cal.values[p.name]
        assert value == held[p.name] if p.name in held else p.low <= value <= p.high
    again = load_calibration(save_calibration(cal, tmp_path / "reduced.toml"))
    assert again.settings() == cal.settings()
    assert again.settings().leg.piston_friction > 0
    ours, residuals = reproduce(again, platform)
    np.testing.assert_allclose(residuals, cal.residuals, atol=1e-4)
    np.testing.assert_allclose(ours, cal.ours, rtol=1e-3)


def test_the_mechanism_chart_draws_from_the_committed_file(tmp_path):
    table = read_calibration_table(calibration_path("paper-upper"))
    assert mechanism_chart(table, tmp_path / "mechanisms.png").stat().st_size > 20_000
