"""The runtime end to end against the simulated rig: normal runs and every fault path.

Each run starts the simulated rig (its own process), runs the loop for a few seconds and
checks the outcome and the tick log. Jitter and overruns are reported, never asserted:
the machine may be loaded. The rig's sensors are patient (tests/helpers.py) except where a
run is about a timeout, which then sets its own.
"""

import copy
import json
import subprocess
import sys

import numpy as np
import pytest
import tomli_w
from stewart_apc_drivers.hexapod.keyfile import write_key_file
from stewart_apc_drivers.simulated_rig.process import SimulatedRig, simulation_spec

from stewart_apc.drivers import DriverFault
from stewart_apc.errors import InputError
from stewart_apc.runtime.loop import run
from stewart_apc.runtime.rig import load_rig, rig_from_dict
from stewart_apc.runtime.startup import StartupFault
from stewart_apc.runtime.tick_row import COLUMNS
from tests.helpers import ROOT, SIM_RIG, explain, patient, read_log, rig_data

pytestmark = pytest.mark.realtime

CLI = [sys.executable, "-m", "stewart_apc", "run", "--config", str(ROOT / "rigs" / "sim.toml")]


def rig_with(**changes):
    return rig_from_dict(rig_data(patient(SIM_RIG), **changes), "test")


def run_simulated(tmp_path, duration=2.0, at_tick=None, action=None, before=None, **changes):
    """Run against the simulated rig; ``before(simulated)`` sets its switches before the
    run starts; the devices' own state is read back after the run (``None`` when the peer
    process is gone)."""
    rig = rig_with(**changes)
    simulated = SimulatedRig(simulation_spec(rig))
    if before is not None:
        before(simulated)
    fired = []

    def on_tick(view):
        if at_tick is not None and view.tick >= at_tick and not fired:
            fired.append(view.tick)
            action(simulated)

    try:
        summary = run(simulated.connect(rig), duration, tmp_path / "ticks.csv", on_tick)
        devices = simulated.state() if simulated.process.poll() is None else None
    finally:
        simulated.close()
    rows = read_log(tmp_path / "ticks.csv", COLUMNS)
    ran = [r for r in rows if r["phase"] == "run"]
    assert len(ran) == summary.ticks
    return summary, rows, ran, devices


def assert_devices_disabled(devices):
    """What the simulated devices themselves report, not what the runtime says."""
    assert not devices["redundant_leg"]["operation_enabled"], devices
    assert devices["redundant_leg"]["velocity_demand"] == 0, devices
    assert devices["hexapod"]["state"] in ("DISABLED", "FAULT"), devices


def assert_backlash_free(ran, threshold):
    forces = np.array([[float(r[f"leg_{i}_N"]) for i in range(1, 7)] for r in ran])
    assert np.all(forces >= threshold), forces.min()


def assert_safe(summary, rows, kind, devices):
    final, why = summary.final_state, explain(summary)
    assert final.state == "safe", why
    assert summary.faults and summary.faults[0]["kind"] == kind, why
    assert final.drives["redundant_leg"] == "disabled", why
    assert final.confirmed and summary.exit_code == 1, why
    assert_devices_disabled(devices)
    assert rows, "the log lost its rows"


@pytest.mark.timeout(90)
def test_100_hz_run_keeps_every_leg_backlash_free_and_logs_every_tick(tmp_path, inner):
    summary, rows, ran, devices = run_simulated(tmp_path, 1.0)
    assert summary.final_state.state == "completed", explain(summary)
    assert summary.final_state.drives == {"redundant_leg": "disabled", "hexapod": "disabled"}
    assert_devices_disabled(devices)
    assert summary.ticks + summary.overruns == 100
    assert_backlash_free(ran, inner.limits.threshold)
    assert {r["status"] for r in ran} <= {"optimal", "safe"}
    assert rows[-1]["phase"] == "safe_state"
    data = summary.as_json()
    assert data["outcome"] == "completed" and summary.exit_code == 0
    assert data["ticks_below_threshold"] == 0 and data["preload_sign_changes"] == 0
    assert data["min_leg_force_N"] >= inner.limits.threshold
    assert {"ticks_in_danger_zone", "min_safe_zone_margin_N", "realtime"} <= set(data)
    print("100 Hz jitter", summary.jitter, "overruns", summary.overruns)


@pytest.mark.timeout(90)
def test_1_khz_run_of_a_load_case_completes_and_logs(tmp_path, inner):
    summary, _, ran, _ = run_simulated(
        tmp_path, 1.0, rate_hz=1000.0, trajectory__case="shear-x", trajectory__duration_scale=0.05
    )
    assert summary.final_state.state == "completed", explain(summary)
    assert summary.ticks + summary.overruns == 1000
    assert_backlash_free(ran, inner.limits.threshold)
    poses = np.array([float(r["length_1_m"]) for r in ran])
    assert np.ptp(poses) > 1e-4  # the platform moved through the load case
    print("1 kHz jitter", summary.jitter, "overruns", summary.overruns)


@pytest.mark.timeout(90)
def test_epos2_fault_mid_run_ends_in_the_safe_state(tmp_path):
    trip = lambda rig: rig.inject("redundant_leg", error_code=0x3210)  # noqa: E731 overvoltage
    summary, rows, _, devices = run_simulated(tmp_path, 3.0, 50, trip)
    assert_safe(summary, rows, "DeviceFault", devices)
    assert "0x3210" in summary.faults[0]["message"]
    assert summary.final_state.drives["hexapod"] == "disabled"
    assert not summary.final_state.preload_ramped  # a faulted drive cannot ramp
    assert 50 <= summary.ticks < 300


@pytest.mark.timeout(90)
def test_load_cell_stall_ends_in_the_safe_state_with_the_preload_ramped(tmp_path, inner):
    stall = lambda rig: rig.inject("load_cell", stall=True)  # noqa: E731
    summary, rows, _, devices = run_simulated(tmp_path, 3.0, 50, stall)
    assert_safe(summary, rows, "SensorStalled", devices)
    final = summary.final_state
    assert final.preload_ramped and abs(final.preload_N - inner.limits.initial) < 10.0
    assert final.drives["hexapod"] == "disabled"
    assert any(r["phase"] == "safe_state" for r in rows)


@pytest.mark.timeout(90)
def test_lost_udp_datagrams_are_counted_and_a_burst_is_stale_telemetry(tmp_path):
    def lose(rig):
        rig.inject("hexapod", loss=0.2)

    summary, _, _, _ = run_simulated(tmp_path / "sparse", 1.5, 20, lose)
    assert summary.final_state.state == "completed", explain(summary)
    assert summary.counters["lost"] > 0

    burst = lambda rig: rig.inject("hexapod", drop=1000)  # noqa: E731 a second at 1 kHz
    stale = {"drivers__hexapod__stale_timeout": 0.2}  # well inside the burst
    summary, rows, _, devices = run_simulated(tmp_path / "burst", 3.0, 50, burst, **stale)
    assert_safe(summary, rows, "StaleTelemetry", devices)


@pytest.mark.timeout(90)
def test_reordered_udp_datagrams_end_in_the_safe_state(tmp_path):
    reorder = lambda rig: rig.inject("hexapod", reorder=1)  # noqa: E731
    summary, rows, _, devices = run_simulated(tmp_path, 3.0, 50, reorder)
    assert_safe(summary, rows, "OutOfOrderTelemetry", devices)


@pytest.mark.timeout(90)
def test_killing_the_peer_process_ends_in_the_safe_state_with_the_log_intact(tmp_path):
    # Nobody answers the disable: each drive is retried for its whole disable timeout.
    kill = lambda rig: rig.kill()  # noqa: E731
    summary, rows, _, devices = run_simulated(
        tmp_path, 3.0, 50, kill, safe_state__disable_timeout_s=0.5
    )
    assert devices is None
    final = summary.final_state
    assert final.state == "safe", explain(summary)
    assert summary.faults[0]["kind"] in {
        "StaleTelemetry",
        "ConnectionLost",
        "CommunicationTimeout",
        "SensorStalled",
    }
    # Nobody is left to take the DISABLE: the driver says so instead of claiming success.
    assert final.drives["hexapod"].startswith("NOT CONFIRMED")
    assert summary.outcome == "unconfirmed" and summary.exit_code == 3
    assert len(rows) >= 50


@pytest.mark.timeout(90)
def test_a_load_no_preload_can_balance_is_infeasible_and_safe(tmp_path):
    crush = lambda rig: rig.inject("load", wrench=[0.0, 0.0, -40_000.0, 0.0, 0.0, 0.0])  # noqa: E731
    summary, rows, ran, devices = run_simulated(tmp_path, 3.0, 50, crush)
    assert_safe(summary, rows, "Infeasible", devices)
    assert ran[-1]["status"] == "infeasible"


def test_unknown_driver_lists_the_installed_ones():
    with pytest.raises(InputError, match="drivers.load_cell.driver.*installed: .*loadcell_serial"):
        rig_with(drivers__load_cell__driver="amti_usb")


@pytest.mark.timeout(60)
def test_a_port_that_does_not_exist_is_a_startup_fault(tmp_path):
    data = copy.deepcopy(SIM_RIG)
    del data["simulation"]
    data["drivers"]["load_cell"]["port"] = "/dev/does-not-exist"
    data["drivers"]["hexapod"]["port"] = 9
    data["drivers"]["hexapod"]["key_file"] = str(tmp_path / "key")
    write_key_file(tmp_path / "key")
    data["drivers"]["redundant_leg"]["port"] = "/dev/does-not-exist-either"
    with pytest.raises(StartupFault, match="load_cell: ConnectionLost.*does-not-exist"):
        run(rig_from_dict(data), 1.0, tmp_path / "ticks.csv")
    assert not (tmp_path / "ticks.csv").exists()


@pytest.mark.timeout(60)
def test_wrong_identity_is_a_startup_fault_and_leaves_the_drives_disabled(tmp_path):
    rig = rig_with(drivers__redundant_leg__product_code=0x1234)
    simulated = SimulatedRig(simulation_spec(rig))
    try:
        with pytest.raises(StartupFault, match="redundant_leg: IdentityMismatch"):
            run(simulated.connect(rig), 1.0, tmp_path / "ticks.csv")
        assert_devices_disabled(simulated.state())
    finally:
        simulated.close()


@pytest.mark.timeout(90)
def test_a_controller_whose_enabled_output_rises_late_still_starts_cleanly(tmp_path):
    """The EPOS2's interlock input follows the controller's "enabled" output through an
    output stage, so it rises after the controller's telemetry reports it enabled: the
    runtime holds the legs until the input leaves its stop level, then enables the drive."""
    summary, _, ran, devices = run_simulated(
        tmp_path, duration=1.0, before=lambda simulated: simulated.inject("interlock", delay=0.25)
    )
    assert summary.final_state.state == "completed", explain(summary)
    assert not summary.faults and ran, explain(summary)
    assert_devices_disabled(devices)


@pytest.mark.timeout(60)
def test_an_enabled_output_that_never_rises_is_a_startup_fault_with_the_drives_disabled(
    tmp_path,
):
    rig = rig_with(startup__enable_timeout_s=0.5)
    simulated = SimulatedRig(simulation_spec(rig))
    try:
        simulated.inject("interlock", cut=True)
        with pytest.raises(StartupFault) as caught:
            run(simulated.connect(rig), 1.0, tmp_path / "ticks.csv")
        assert_devices_disabled(simulated.state())
    finally:
        simulated.close()
    assert str(caught.value) == (
        "drivers.redundant_leg: EnableTimeout: waited 0.5 s (startup.enable_timeout_s) for "
        "interlock input 1 to leave its stop level (low)"
    )
    assert not (tmp_path / "ticks.csv").exists()


@pytest.mark.timeout(60)
def test_malformed_load_cell_frames_are_a_startup_fault(tmp_path):
    # No frame ever parses: the start waits out the whole window the stall timeout gives a
    # first good frame (ten of them), so a short one here, not the other runs' patient one.
    rig = rig_with(
        drivers__load_cell__layout={"format": "ascii"}, drivers__load_cell__stall_timeout=0.1
    )
    spec = simulation_spec(rig_with())  # the peer keeps streaming binary frames
    simulated = SimulatedRig(spec)
    try:
        with pytest.raises(StartupFault, match="load_cell") as caught:
            run(simulated.connect(rig), 1.0, tmp_path / "ticks.csv")
        assert isinstance(caught.value.fault, DriverFault)
    finally:
        simulated.close()


@pytest.mark.timeout(90)
def test_cli_run_prints_the_json_summary(tmp_path):
    log = tmp_path / "cli.csv"
    config = tmp_path / "rig.toml"
    config.write_text(tomli_w.dumps(patient(SIM_RIG)))
    done = subprocess.run(
        [
            *CLI[:-1],
            str(config),
            "--duration",
            "1",
            "--json",
            "--log",
            str(log),
        ],
        capture_output=True,
        text=True,
        timeout=80,
        cwd=tmp_path,
    )
    assert done.returncode == 0, explain(json.loads(done.stdout or "null"), done.stderr)
    data = json.loads(done.stdout)
    assert data["final_state"]["state"] == "completed" and data["log"] == str(log)
    assert data["outcome"] == "completed" and data["final_state"]["disable_confirmed"]
    assert "real-time:" in done.stderr
    assert len(read_log(log, COLUMNS)) >= data["ticks"]


def test_cli_bad_rate_is_one_line_and_exit_code_2(tmp_path):
    done = subprocess.run(
        [
            *CLI,
            "--rate",
            "5000",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and "--rate" in done.stderr


def test_gains_the_loop_model_calls_unstable_are_refused_before_any_drive():
    rig = rig_with(force_control__position_gain=30.0, force_control__force_filter_s=0.01)
    with pytest.raises(InputError, match=r"force_control.position_gain = 30.0: .* unstable"):
        run(rig, 1.0, "unused.csv")


@pytest.mark.timeout(120)
def test_an_unstable_force_loop_is_caught_by_the_guard_within_ticks(tmp_path, inner):
    # Eq. 22 with the paper's 10 ms low-pass and a 100/s position loop: unstable at any
    # driver-cycle delay of 10 ms or more (loop model: -5 dB, 15 Hz), allowed on purpose.
    summary, _, ran, devices = run_simulated(
        tmp_path,
        20.0,
        force_control__position_gain=100.0,
        force_control__force_filter_s=0.01,
        force_control__allow_unstable_gains=True,
        force_control__preload_deadband_N=1.0,
    )
    fault = summary.faults[0] if summary.faults else {}
    print("unstable loop:", fault, summary.as_json()["min_leg_force_N"])
    kinds = {"growing_oscillation", "redundant_out_of_range", "leg_below_threshold"}
    assert fault.get("kind") in kinds, summary.faults
    assert summary.ticks < 200  # caught within two seconds, not after twenty
    # Such a loop drops legs within ticks (only the preflight's refusal prevents that);
    # the guard bounds the exposure: no run of ticks below f_bt longer than below_ticks + 1.
    forces = np.array([[float(r[f"leg_{i}_N"]) for i in range(1, 7)] for r in ran])
    below = (forces.min(axis=1) < inner.limits.threshold).astype(int)
    longest = max((len(run) for run in "".join(map(str, below)).split("0")), default=0)
    assert longest <= 3, below
    assert_devices_disabled(devices)
    assert summary.exit_code == 1


@pytest.mark.timeout(60)
def test_predictive_strategy_plans_over_the_rig_forecast_without_backlash(tmp_path, inner):
    # A rig file asking for the planning strategy: the runtime previews the prescribed load
    # case (three 1 s cycles, so the last cycle forecasts the wrench from the second on).
    changes = {"strategy": "predictive", "trajectory__case": "shear-x"}
    data = rig_data(patient(SIM_RIG), trajectory__duration_scale=0.02, **changes)
    (tmp_path / "rig.toml").write_text(tomli_w.dumps(data))
    rig = load_rig(tmp_path / "rig.toml")
    assert rig.strategy == "predictive" and rig.case is not None
    simulated = SimulatedRig(simulation_spec(rig))
    try:
        summary = run(simulated.connect(rig), 3.5, tmp_path / "ticks.csv")
    finally:
        simulated.close()
    ran = [r for r in read_log(tmp_path / "ticks.csv", COLUMNS) if r["phase"] == "run"]
    assert summary.final_state.state == "completed", explain(summary)
    assert summary.stats.ticks_below_threshold == 0
    assert_backlash_free(ran, inner.limits.threshold)
    assert {r["status"] for r in ran} <= {"optimal", "safe"}
    poses = np.array([float(r["length_1_m"]) for r in ran])
    assert np.ptp(poses) > 1e-4  # the platform moved through the load case
    print("predictive on the rig: compute us p50", np.median([float(r["compute_us"]) for r in ran]))


@pytest.mark.timeout(60)
def test_the_drives_are_disabled_before_the_collector_runs_again(tmp_path, monkeypatch):
    """A full collection pauses the process for tens of milliseconds: the run keeps the
    collector off until every drive is disabled and confirmed, then turns it back on."""
    import gc

    import stewart_apc.runtime.loop as loop

    during = []

    def shut_down(drivers, disable_timeout):
        during.append(gc.isenabled())
        return real(drivers, disable_timeout)

    real = loop.shut_down
    monkeypatch.setattr(loop, "shut_down", shut_down)
    assert gc.isenabled()
    summary, *_, devices = run_simulated(tmp_path, duration=1.0)
    assert during == [False], summary.final_state  # however the run ended
    assert gc.isenabled()
    assert_devices_disabled(devices)
