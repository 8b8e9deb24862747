"""Every way out of ``stewart-apc run``, judged by the devices, not by the runtime's report.

Each scenario serves the simulated rig on its own (``stewart-apc simulate rig``), runs the
runtime against it as a separate process, does something to the runtime, the peers, the
disk or the link, and then asks the simulated devices themselves for their state: the
EPOS2's statusword and velocity demand, the hexapod controller's state. The tick log must
parse whole, row by row, whatever happened.
"""

from __future__ import annotations

import contextlib
import json
import os
import random
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time
import tomllib
from pathlib import Path

import pytest
import tomli_w
from stewart_apc_drivers.hexapod.wire import (
    ControllerState,
    Setpoint,
    SetpointMode,
    Telemetry,
    encode,
)
from stewart_apc_drivers.simulated_rig.commands import query

from stewart_apc.cli import main
from stewart_apc.config import read_toml
from stewart_apc.runtime.rig import rig_from_dict
from stewart_apc.runtime.rig_simulator import rig_simulator
from stewart_apc.runtime.tick_row import COLUMNS
from tests.helpers import (
    PATIENT_S,
    ROOT,
    explain,
    memberships,
    needs_multicast_over_loopback,
    patient,
    read_log,
    rig_data,
    rows_so_far,
)

PYTHON = [sys.executable, "-m", "stewart_apc"]
START = 90.0  # s: a spawned interpreter imports numpy, scipy, pinocchio and numba's cache
DEVICE_TIMEOUT = 10.0  # s: generous on a loaded 2-core machine; the devices' own are < 1 s

pytestmark = pytest.mark.timeout(240)


def rig_file(directory: Path, **changes) -> Path:
    """rigs/sim.toml with patient sensors (tests/helpers.py: no scenario here is about a
    stale sensor) and ``table__key=value`` changes (``None`` deletes the key)."""
    path = directory / "rig.toml"
    path.write_text(tomli_w.dumps(rig_data(patient(rig_data()), **changes)))
    return path


class ServedRig:
    """The simulated rig served on its own, as ``stewart-apc simulate rig`` serves it: the
    devices outlive the runtime. In a thread of this process (the simulator plugin's own
    ``serve``, which that command calls) unless ``process``: a scenario about the rig's
    process (one that kills it), or one whose own work here would starve the devices of
    the interpreter lock, serves it as the command, in an interpreter of its own."""

    def __init__(self, directory: Path, config: Path, process: bool = False):
        self.connect = directory / "connect.toml"
        self.control = directory / "rig.sock"
        self.process: subprocess.Popen[str] | None = None
        self.thread: threading.Thread | None = None
        self.stop = threading.Event()
        if process:
            self.ports = self._start_process(config)
        else:
            self.ports = self._start_thread(config)

    def _start_process(self, config: Path) -> dict:
        self.process = subprocess.Popen(
            [*PYTHON, "simulate", "rig", "--config", str(config)]
            + ["--connect", str(self.connect), "--control", str(self.control)],
            stdout=subprocess.PIPE,
            text=True,
        )
        line = _readline(self.process.stdout, START)
        assert line, "the simulated rig did not start"
        return json.loads(line)["ports"]

    def _start_thread(self, config: Path) -> dict:
        data = read_toml(config, "--config", "rig file")
        rig = rig_from_dict(data, str(config))
        simulator = rig_simulator(rig)
        self.thread = threading.Thread(
            target=simulator.serve,
            args=(rig, data, self.control, self.connect, self.stop),
            name="served rig",
            daemon=True,
        )
        self.thread.start()
        # The control socket answers once the peers listen and the connect file is written
        # (the plugin writes it before it accepts a command).
        started = time.monotonic()
        while True:
            assert self.thread.is_alive(), "the simulated rig did not start"
            with contextlib.suppress(OSError):
                self.state()
                break
            assert time.monotonic() - started < START, "the simulated rig did not start"
            time.sleep(0.01)
        drivers = tomllib.loads(self.connect.read_text())["drivers"]
        return {role: table["port"] for role, table in drivers.items()}

    def state(self) -> dict:
        return query(self.control, "state")

    def inject(self, peer: str, **switches) -> object:
        return query(self.control, peer, **switches)

    def wait_disabled(self, timeout: float = DEVICE_TIMEOUT) -> tuple[dict, float]:
        """Poll the devices until both report disabled; their state and the time taken."""
        started = time.monotonic()
        while True:
            state = self.state()
            if _disabled(state) or time.monotonic() - started > timeout:
                return state, time.monotonic() - started
            time.sleep(0.02)

    def kill(self) -> None:
        """Kill the rig's process outright, as a crash would."""
        assert self.process is not None, "only a rig served as a process can be killed"
        self.process.kill()
        self.process.wait()

    def close(self) -> None:
        if self.thread is not None:
            self.stop.set()
            self.thread.join(10)
            assert not self.thread.is_alive(), "the simulated rig did not stop"
            return
        assert self.process is not None
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(10)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        self.process.stdout.close()


def _disabled(state: dict) -> bool:
    leg, hexapod = state["redundant_leg"], state["hexapod"]
    return (
        not leg["operation_enabled"]
        and leg["velocity_demand"] == 0
        and hexapod["state"] in ("DISABLED", "FAULT")
    )


def _readline(stream, timeout: float) -> str:
    import select

    ready, _, _ = select.select([stream], [], [], timeout)
    return stream.readline() if ready else ""


@pytest.fixture
def workdir():
    # Unix socket paths are limited to about 100 bytes: keep them short.
    with tempfile.TemporaryDirectory(prefix="apc-") as directory:
        yield Path(directory)


@pytest.fixture
def served(workdir):
    rigs: list[ServedRig] = []

    def start(process: bool = False, **changes) -> ServedRig:
        rig = ServedRig(workdir, rig_file(workdir, **changes), process)
        rigs.append(rig)
        return rig

    yield start
    for rig in rigs:
        rig.close()


class Runtime:
    """``stewart-apc run --json`` against a served rig, as a process of its own."""

    def __init__(self, config: Path, log: Path, duration: float = 60.0, *extra: str):
        self.log = log
        self.stderr = ""
        self.process = subprocess.Popen(
            [*PYTHON, "run", "--config", str(config), "--duration", str(duration)]
            + ["--json", "--log", str(log), *extra],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )

    def wait_rows(self, rows: int, phase: str = "run", timeout: float = START) -> None:
        started = time.monotonic()
        while time.monotonic() - started < timeout:
            if self.process.poll() is not None:
                raise AssertionError(f"the runtime ended early: {self.process.stderr.read()}")
            if sum(r["phase"] == phase for r in rows_so_far(self.log, COLUMNS)) >= rows:
                return
            time.sleep(0.05)
        raise AssertionError(f"no {rows} {phase} rows within {timeout} s")

    def signal(self, sig: int) -> None:
        self.process.send_signal(sig)

    def finish(self, timeout: float = 60.0) -> tuple[int, dict | None, str]:
        out, self.stderr = self.process.communicate(timeout=timeout)
        summary = json.loads(out) if out.strip() else None
        return self.process.returncode, summary, self.stderr


def parse_log(path: Path) -> list[dict]:
    """Every row of a tick log, each one whole: a torn row fails here."""
    return read_log(path, COLUMNS)


def report(name: str, **found) -> None:
    """One line per scenario for the record (pytest -s shows them)."""
    print(f"scenario {name}: " + ", ".join(f"{k}={v}" for k, v in found.items()))


def assert_ended_safe(rig, runtime, code, summary, name, expected_code=1):
    state = rig.state()
    rows = parse_log(runtime.log)
    report(
        name,
        exit=code,
        outcome=summary and summary["outcome"],
        statusword=hex(state["redundant_leg"]["statusword"]),
        velocity=state["redundant_leg"]["velocity_demand"],
        hexapod=state["hexapod"]["state"],
        rows=len(rows),
    )
    why = explain(summary, runtime.stderr)
    assert code == expected_code, f"exit {code}\n{why}"
    assert _disabled(state), f"{state}\n{why}"
    assert summary["final_state"]["disable_confirmed"] is True, why
    assert set(summary["final_state"]["drives"].values()) == {"disabled"}, why
    return rows, state


@pytest.mark.realtime
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_a_signal_ramps_the_preload_then_disables_both_drives(served, workdir, sig):
    rig = served()
    runtime = Runtime(rig.connect, workdir / "log.csv")
    runtime.wait_rows(50)
    assert not _disabled(rig.state())  # both drives really were enabled
    runtime.signal(sig)
    code, summary, _ = runtime.finish()
    rows, _ = assert_ended_safe(rig, runtime, code, summary, signal.Signals(sig).name)
    assert summary["outcome"] == "stopped"
    assert summary["final_state"]["reason"] == f"stopped by {signal.Signals(sig).name}"
    assert summary["final_state"]["preload_ramped"] is True
    assert rows[-1]["phase"] == "safe_state"


@pytest.mark.realtime
def test_a_second_sigint_during_the_ramp_skips_to_the_disable(served, workdir):
    # A far safe value and a slow ramp: the ramp would take seconds.
    rig = served(
        safe_state__preload_N=-300.0, safe_state__ramp_N_s=20.0, safe_state__timeout_s=30.0
    )
    runtime = Runtime(rig.connect, workdir / "log.csv")
    runtime.wait_rows(50)
    runtime.signal(signal.SIGINT)
    runtime.wait_rows(5, phase="safe_state")
    runtime.signal(signal.SIGINT)
    code, summary, _ = runtime.finish()
    rows, _ = assert_ended_safe(rig, runtime, code, summary, "SIGINT twice")
    assert summary["final_state"]["preload_ramped"] is False
    assert "second signal" in summary["final_state"]["reason"]
    assert sum(r["phase"] == "safe_state" for r in rows) < 20 * 100 / 20


@pytest.mark.realtime
def test_sigkill_leaves_the_devices_to_disable_themselves(served, workdir):
    rig = served()
    runtime = Runtime(rig.connect, workdir / "log.csv")
    runtime.wait_rows(50)
    runtime.signal(signal.SIGKILL)
    runtime.process.wait(10)
    state, took = rig.wait_disabled()
    rows = parse_log(runtime.log)
    report(
        "SIGKILL",
        exit=runtime.process.returncode,
        statusword=hex(state["redundant_leg"]["statusword"]),
        velocity=state["redundant_leg"]["velocity_demand"],
        hexapod=state["hexapod"]["state"],
        disabled_after_s=round(took, 3),
        rows=len(rows),
    )
    assert runtime.process.returncode == -signal.SIGKILL
    assert _disabled(state), state
    assert len(rows) >= 50


def canopen_leg() -> dict:
    """The redundant leg's EPOS2 on CANopen over a udp_multicast bus of this run's own (a
    group of 239.255.0.0/16; the served rig picks a free UDP port) and no interlock input,
    so that only the heartbeat watch can stop the drive when the runtime dies. The
    heartbeat timeout is the product's own; the TPDO wait is patient."""
    leg = "drivers__redundant_leg__"
    group = f"239.255.{random.randrange(256)}.{random.randrange(1, 255)}"
    changes: dict = {f"{leg}{key}": None for key in RS232_ONLY}
    return changes | {
        f"{leg}driver": "epos2_canopen",
        f"{leg}interface": "udp_multicast",
        f"{leg}channel": group,
        f"{leg}feedback_timeout": PATIENT_S,
    }


RS232_ONLY = ("timeout", "retries", "interlock_input", "interlock_stop_level")


@pytest.mark.realtime
@needs_multicast_over_loopback
def test_sigkill_over_canopen_stops_the_drive_on_the_lost_heartbeat(served, workdir):
    changes = canopen_leg()
    rig = served(**changes)
    runtime = Runtime(rig.connect, workdir / "log.csv")
    runtime.wait_rows(50)
    leg = rig.state()["redundant_leg"]
    assert leg["operation_enabled"] and leg["heartbeat_losses"] == []
    # The bus's group is joined on the loopback interface only.
    assert memberships(changes["drivers__redundant_leg__channel"]) == {"lo"}
    runtime.signal(signal.SIGKILL)
    killed = time.monotonic()
    runtime.process.wait(10)
    while rig.state()["redundant_leg"]["operation_enabled"]:
        assert time.monotonic() - killed < DEVICE_TIMEOUT, "the drive is still enabled"
        time.sleep(0.005)
    stopped_after = time.monotonic() - killed
    state, _ = rig.wait_disabled()
    leg = state["redundant_leg"]
    losses = leg["heartbeat_losses"]
    report(
        "SIGKILL over CANopen",
        exit=runtime.process.returncode,
        statusword=hex(leg["statusword"]),
        velocity=leg["velocity_demand"],
        drive_stopped_after_s=round(stopped_after, 3),
        silence_s=[round(loss["silence"], 4) for loss in losses],
        hexapod=state["hexapod"]["state"],
        rows=len(parse_log(runtime.log)),
    )
    assert runtime.process.returncode == -signal.SIGKILL
    # The heartbeat consumer acted once, on the killed master (node 127), past its timeout.
    (loss,) = losses
    assert (loss["producer"], loss["timeout"]) == (127, 0.1)
    assert loss["silence"] > loss["timeout"]
    # Quick stop, ending disabled (0x605A = 2): switch on disabled, no demand.
    assert leg["statusword"] == 0x0140 and leg["velocity_demand"] == 0
    assert stopped_after < loss["timeout"] + 3.0  # what a loaded machine may add
    assert _disabled(state), state


@pytest.mark.realtime
@pytest.mark.parametrize("stall_s", [0.15, 0.5])
def test_an_epos2_stall_during_the_safe_state_still_ends_disabled(served, workdir, stall_s):
    rig = served()
    runtime = Runtime(rig.connect, workdir / "log.csv")
    runtime.wait_rows(50)
    runtime.signal(signal.SIGTERM)
    rig.inject("redundant_leg", stall=stall_s)
    code, summary, _ = runtime.finish()
    assert_ended_safe(rig, runtime, code, summary, f"EPOS2 stall {stall_s} s")


@pytest.mark.realtime
def test_a_killed_peer_is_reported_unconfirmed_with_its_own_exit_code(served, workdir):
    # Nobody answers the disable: each drive is retried for its whole disable timeout.
    rig = served(process=True, safe_state__disable_timeout_s=0.5)
    runtime = Runtime(rig.connect, workdir / "log.csv")
    runtime.wait_rows(50)
    rig.kill()
    code, summary, err = runtime.finish()
    rows = parse_log(runtime.log)
    report("peer killed", exit=code, outcome=summary and summary["outcome"], rows=len(rows))
    why = f"exit {code}\n{explain(summary, err)}"
    assert code == 3 and summary and summary["outcome"] == "unconfirmed", why
    assert "NOT CONFIRMED" in err
    assert summary["final_state"]["disable_confirmed"] is False
    assert len(rows) >= 50


@pytest.fixture
def small_disk(workdir):
    mount = workdir / "disk"
    mount.mkdir()
    done = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=48k", "tmpfs", str(mount)], capture_output=True
    )
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.decode().strip()}")
    yield mount
    subprocess.run(["umount", "-l", str(mount)], check=False)


@pytest.mark.realtime
def test_a_full_disk_ends_safe_and_every_logged_row_parses(served, small_disk):
    rig = served()
    runtime = Runtime(rig.connect, small_disk / "log.csv")
    code, summary, _ = runtime.finish(timeout=120)
    rows, _ = assert_ended_safe(rig, runtime, code, summary, "disk full")
    assert summary["faults"][0]["kind"] == "LogWriteError", summary["faults"]
    assert "No space left" in summary["faults"][0]["message"]
    assert len(rows) > 20


@pytest.mark.realtime
def test_an_unwritable_log_is_bad_input_before_any_drive_is_enabled(
    served, workdir, capsys, monkeypatch
):
    rig = served()
    blocker = workdir / "file"
    blocker.write_text("")
    argv = ("--config", str(rig.connect), "--duration", "1", "--log", str(blocker / "log.csv"))
    code, err = run_in_process(capsys, monkeypatch, workdir, *argv)
    assert code == 2 and err.count("\n") == 1 and "--log" in err, err
    assert _disabled(rig.state())


PREFLIGHT_ERRORS = {
    "cycle_hz zero": ({"drivers__redundant_leg__cycle_hz": 0}, "drivers.redundant_leg.cycle_hz"),
    "stale_timeout negative": (
        {"drivers__redundant_leg__stale_timeout": -0.1},
        "drivers.redundant_leg.stale_timeout",
    ),
    "cycle_hz negative": ({"drivers__redundant_leg__cycle_hz": -100}, "cycle_hz"),
    "screw_lead missing": ({"drivers__redundant_leg__screw_lead": None}, "screw_lead"),
    "max_velocity missing": ({"drivers__redundant_leg__max_velocity": None}, "max_velocity"),
    "a string for a number": ({"drivers__redundant_leg__max_velocity": "fast"}, "max_velocity"),
    "rate_Hz typo": ({"rate_Hz": 1000}, "did you mean 'rate_hz'"),
    "stratgy typo": ({"stratgy": "qp"}, "did you mean 'strategy'"),
    "ramp_N_per_s typo": ({"safe_state__ramp_N_per_s": 50}, "did you mean 'ramp_N_s'"),
    "negative rate": ({"rate_hz": -100}, "rate_hz"),
    "bad simulation table": ({"simulation__stiffness": [1.0, 2.0]}, "simulation.stiffness"),
    "unknown driver key": ({"drivers__hexapod__hold_timout_ms": 100}, "hold_timout_ms"),
}


def run_in_process(capsys, monkeypatch, workdir: Path, *argv: str) -> tuple[int, str]:
    """``stewart-apc run ARGV`` in this interpreter, in ``workdir``: exit code, stderr."""
    monkeypatch.chdir(workdir)
    code = main(["run", *argv])
    return code, capsys.readouterr().err


@pytest.mark.parametrize("name", sorted(PREFLIGHT_ERRORS))
def test_preflight_errors_are_one_line_exit_2(capsys, monkeypatch, workdir, name):
    changes, expected = PREFLIGHT_ERRORS[name]
    config = rig_file(workdir, **changes)
    argv = ("--config", str(config), "--duration", "1", "--log", "x.csv")
    code, err = run_in_process(capsys, monkeypatch, workdir, *argv)
    report(f"preflight {name}", exit=code, stderr=err.strip())
    assert code == 2 and err.count("\n") == 1, err
    assert expected in err
    assert not (workdir / "x.csv").exists()


@pytest.mark.parametrize("duration", ["inf", "1e9", "nan", "0"])
def test_absurd_durations_are_refused_before_anything_starts(
    capsys, monkeypatch, workdir, duration
):
    config = str(ROOT / "rigs" / "sim.toml")
    code, err = run_in_process(
        capsys, monkeypatch, workdir, "--config", config, "--duration", duration
    )
    assert code == 2 and "--duration" in err, err
    assert not list(workdir.iterdir())  # no log opened


def test_a_fifo_rig_file_is_refused_not_waited_on(capsys, monkeypatch, workdir):
    fifo = workdir / "rig.toml"
    os.mkfifo(fifo)
    code, err = run_in_process(capsys, monkeypatch, workdir, "--config", str(fifo))
    assert code == 2 and "not a regular file" in err, err


#: A rig whose check runs in this process: the check asks for the real-time footing it
#: reports, and would lock this whole process's memory (mlockall) for the while.
NO_REALTIME = {"realtime__priority": 0, "realtime__lock_memory": False}


def check(rig: ServedRig, workdir: Path, capsys) -> str:
    """``stewart-apc run --check`` against the served rig, in this process; it must pass.
    Its stdout."""
    argv = ["run", "--check", "--config", str(rig.connect), "--log", str(workdir / "l.csv")]
    code = main(argv)
    out, err = capsys.readouterr()
    assert code == 0, err
    return out


@pytest.mark.realtime
def test_check_configures_every_driver_and_enables_none(served, workdir, capsys):
    rig = served(**NO_REALTIME)
    out = check(rig, workdir, capsys)
    for role in ("hexapod", "redundant_leg", "load_cell"):
        assert f"drivers.{role}" in out
    assert "no drive was enabled" in out
    assert "quick-stops on interlock input 1" in out and "WARNING" not in out
    assert _disabled(rig.state())
    assert not (workdir / "l.csv").exists()


@pytest.mark.realtime
def test_an_rs232_drive_nothing_stops_if_the_runtime_dies_runs_only_when_the_rig_says_so(
    served, workdir, capsys
):
    unprotected = {"drivers__redundant_leg__interlock_input": None}
    config = rig_file(workdir, **unprotected)
    assert main(["run", "--check", "--config", str(config)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "drivers.redundant_leg.interlock_input = None" in err, err
    assert "nothing stops the drive" in err and "allow_without_interlock = true" in err, err
    rig = served(**unprotected, **NO_REALTIME, drivers__redundant_leg__allow_without_interlock=True)
    out = check(rig, workdir, capsys)
    assert "WARNING: nothing stops the EPOS2 if the runtime dies" in out


@pytest.mark.realtime
def test_forged_datagrams_move_nothing_and_are_counted(served, workdir):
    # The rig in a process of its own: in this one, the forger's burst holds the interpreter
    # lock and the controller's socket overflows before the controller reads a datagram.
    rig = served(process=True)
    runtime = Runtime(rig.connect, workdir / "log.csv", 2.5)
    runtime.wait_rows(50)
    forger = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    with contextlib.closing(forger):
        rows_before = parse_log(runtime.log)
        lengths = tuple(float(rows_before[-1][f"length_{i}_m"]) + 0.01 for i in range(1, 7))
        move = Setpoint(heartbeat=1, mode=SetpointMode.LEGS, enable=True, values=lengths)
        for sequence in range(100):
            # Well-formed set-points 10 mm out, sealed with a guessed key; and junk.
            datagram = encode(move, 10_000 + sequence, 0, key=bytes(32))
            forger.sendto(datagram, ("127.0.0.1", rig.ports["hexapod"]))
            forger.sendto(b"HXPL" + bytes(200), ("127.0.0.1", rig.ports["hexapod"]))
        forger.settimeout(0.3)
        with pytest.raises(TimeoutError):
            forger.recvfrom(4096)  # no telemetry for a stranger
    assert runtime.process.poll() is None, "the run ended before the forgery was over"
    code, summary, err = runtime.finish()
    counters = rig.state()["hexapod"]["counters"]
    rows = parse_log(runtime.log)
    report("forged datagrams", exit=code, counters=counters, rows=len(rows))
    assert code == 0, explain(summary, err)
    assert counters["forged"] + counters["foreign"] >= 100 and counters["malformed"] >= 100
    ran = [r for r in rows if r["phase"] == "run"]
    first = float(rows_before[0]["length_1_m"])
    assert max(abs(float(r["length_1_m"]) - first) for r in ran) < 1e-3  # held still


@pytest.mark.realtime
def test_nan_telemetry_is_a_communication_fault_that_ends_safe(served, workdir):
    rig = served()
    runtime = Runtime(rig.connect, workdir / "log.csv")
    runtime.wait_rows(50)
    rig.inject("hexapod", nan_telemetry=True)
    code, summary, _ = runtime.finish()
    rig.inject("hexapod", nan_telemetry=False)
    assert_ended_safe(rig, runtime, code, summary, "NaN telemetry")
    assert summary["faults"][0]["kind"] not in ("InputError", "ValueError"), summary["faults"]


@pytest.mark.realtime
def test_a_frozen_load_cell_ends_the_run_safe_as_a_stalled_sensor(served, workdir):
    rig = served()
    runtime = Runtime(rig.connect, workdir / "log.csv", 30.0)
    runtime.wait_rows(50)
    rig.inject("load_cell", freeze=True)  # the amplifier sends its last frame over and over
    code, summary, err = runtime.finish()
    assert_ended_safe(rig, runtime, code, summary, "frozen load cell")
    fault = summary["faults"][0]
    assert fault["kind"] == "SensorStalled", explain(summary, err)
    assert "frame counter stuck at" in fault["message"], explain(summary, err)


@pytest.mark.realtime
@pytest.mark.parametrize(("tolerance", "replays", "expected"), [(0, 1, 1), (3, 2, 0), (3, 50, 1)])
def test_replayed_telemetry_is_dropped_and_counted(served, workdir, tolerance, replays, expected):
    """A replayed datagram is dropped and counted; more than the rig's
    ``bad_datagram_tolerance`` within its window (1 s) end the run safe."""
    rig = served(drivers__hexapod__bad_datagram_tolerance=tolerance)
    runtime = Runtime(rig.connect, workdir / "log.csv", 2.0)
    runtime.wait_rows(50)
    rig.inject("hexapod", replay=replays)  # the next telemetry datagrams arrive twice
    code, summary, err = runtime.finish()
    name = f"{replays} replayed telemetry, tolerance {tolerance}"
    report(name, exit=code, counters=summary["counters"])
    if expected == 0:
        assert code == 0 and _disabled(rig.state()), explain(summary, err)
        assert summary["counters"]["replayed"] == replays
        return
    assert summary["counters"]["replayed"] > tolerance
    assert_ended_safe(rig, runtime, code, summary, name)
    assert summary["faults"][0]["kind"] == "OutOfOrderTelemetry", explain(summary, err)


def spoof(raw: socket.socket, source: int, destination: int, payload: bytes) -> None:
    """Send ``payload`` to 127.0.0.1:``destination`` as if from 127.0.0.1:``source``: an
    IPv4 header and a UDP header of our own through a raw socket (the kernel fills in the
    IP checksum; a UDP checksum of 0 is none)."""
    udp = struct.pack("!HHHH", source, destination, 8 + len(payload), 0) + payload
    loopback = socket.inet_aton("127.0.0.1")
    ip = struct.pack(
        "!BBHHHBBH4s4s", 0x45, 0, 20 + len(udp), 0, 0, 64, socket.IPPROTO_UDP, 0, loopback, loopback
    )
    raw.sendto(ip + udp, ("127.0.0.1", 0))


def link_port(controller: int) -> int:
    """The local port of the runtime's link: the UDP socket connected to the controller."""
    remote = f"0100007F:{controller:04X}"
    rows = [line.split() for line in Path("/proc/net/udp").read_text().splitlines()[1:]]
    (local,) = [row[1] for row in rows if row[2] == remote]
    return int(local.split(":")[1], 16)


@pytest.fixture
def raw_socket():
    try:
        raw = socket.socket(socket.AF_INET, socket.SOCK_RAW, socket.IPPROTO_RAW)
    except PermissionError:
        pytest.skip("sending from another's address takes a raw socket (CAP_NET_RAW)")
    with contextlib.closing(raw):
        yield raw


@pytest.mark.realtime
@pytest.mark.parametrize(("datagrams", "expected"), [(1, 0), (200, 1)])
def test_forged_telemetry_from_the_controllers_address_ends_a_run_only_as_a_flood(
    served, workdir, raw_socket, datagrams, expected
):
    """Telemetry with a tag made without the key, sent to the runtime's link from the
    controller's own address and port, as a process on the same host can: one is dropped
    and counted (the default bad_datagram_tolerance, 3 in any second), a flood ends the run
    safe, the devices read back disabled."""
    rig = served()
    runtime = Runtime(rig.connect, workdir / "log.csv", 2.5)
    runtime.wait_rows(50)
    controller = rig.ports["hexapod"]
    legs = tuple(float(parse_log(runtime.log)[-1][f"length_{i}_m"]) for i in range(1, 7))
    forged = Telemetry(0, 0, 1, ControllerState.ENABLED, 0, legs, (0.0,) * 6, 0.0)
    datagram = encode(forged, 2**31, 0, key=bytes(32))
    client = link_port(controller)
    for _ in range(datagrams):
        spoof(raw_socket, controller, client, datagram)
    code, summary, err = runtime.finish()
    name = f"{datagrams} forged from the controller's address"
    report(name, exit=code, counters=summary["counters"])
    if expected == 0:
        assert code == 0 and _disabled(rig.state()), explain(summary, err)
        assert summary["counters"]["forged"] == 1
        return
    assert_ended_safe(rig, runtime, code, summary, name)
    fault = summary["faults"][0]
    assert fault["kind"] == "BadTag", explain(summary, err)
    assert "4 bad datagrams within" in fault["message"], explain(summary, err)


@pytest.mark.realtime
def test_a_controller_that_only_claims_to_disable_is_caught_by_the_read_back(served, workdir):
    rig = served()
    runtime = Runtime(rig.connect, workdir / "log.csv")
    runtime.wait_rows(50)
    rig.inject("hexapod", stuck_enabled=True)  # answers DISABLE with OK, stays enabled
    runtime.signal(signal.SIGTERM)
    code, summary, err = runtime.finish()
    # Once the runtime has gone, the controller's own heartbeat timeout disables it.
    state, took = rig.wait_disabled()
    report(
        "controller stuck enabled",
        exit=code,
        outcome=summary["outcome"],
        drives=summary["final_state"]["drives"],
        hexapod_later=state["hexapod"]["state"],
        disabled_after_s=round(took, 3),
    )
    assert code == 3 and summary["outcome"] == "unconfirmed", explain(summary, err)
    assert summary["final_state"]["drives"]["hexapod"].startswith("NOT CONFIRMED")
    assert summary["final_state"]["drives"]["redundant_leg"] == "disabled"
    assert "SAFE STATE NOT CONFIRMED" in err
    assert _disabled(state)
