"""Driver lifecycle, command watchdog and the driver registry."""

import threading

import pytest

from stewart_apc.drivers import (
    Driver,
    DriverFault,
    IllegalTransition,
    LifecycleState,
    VelocityCommand,
    WatchdogExpired,
    available_drivers,
    load_driver,
)
from stewart_apc.errors import InputError


class RecordingDriver(Driver):
    """A driver with no hardware: it records what the lifecycle asks of it."""

    name = "recording"

    def __init__(self, config):
        super().__init__(config)
        self.calls = []
        self.commands = []
        self.safe_sent = threading.Event()

    def _on_configure(self):
        self.calls.append("configure")

    def _on_activate(self):
        self.calls.append("activate")

    def _on_read(self):
        return len(self.commands)

    def _on_write(self, command):
        self.commands.append(command)
        if command == self._safe_command():
            self.safe_sent.set()

    def _safe_command(self):
        return VelocityCommand(0.0)

    def _on_deactivate(self):
        self.calls.append("deactivate")

    def _on_close(self):
        self.calls.append("close")


@pytest.mark.timeout(30)
def test_lifecycle_runs_configure_activate_cycle_deactivate_close():
    driver = RecordingDriver({"watchdog_timeout": 30.0})
    assert driver.state is LifecycleState.UNCONFIGURED
    driver.configure()
    assert driver.state is LifecycleState.INACTIVE
    driver.activate()
    driver.write(VelocityCommand(0.01))
    assert driver.read() == 1
    driver.deactivate()
    assert driver.state is LifecycleState.INACTIVE
    driver.close()
    assert driver.state is LifecycleState.FINALIZED
    assert driver.calls == ["configure", "activate", "deactivate", "close"]


@pytest.mark.parametrize(
    ("steps", "call"),
    [
        ([], "activate"),
        ([], "read"),
        (["configure"], "configure"),
        (["configure"], "write"),
        (["configure"], "deactivate"),
        (["configure", "close"], "configure"),
        (["configure", "close"], "read"),
        (["configure", "close"], "close"),
    ],
)
def test_illegal_transitions_raise_a_typed_error_naming_call_and_state(steps, call):
    driver = RecordingDriver({})
    for step in steps:
        getattr(driver, step)()
    state = driver.state
    with pytest.raises(IllegalTransition, match=f"{call}\\(\\).*{state.value}"):
        if call == "write":
            driver.write(VelocityCommand(0.0))
        else:
            getattr(driver, call)()
    assert driver.state is state


@pytest.mark.timeout(30)
def test_close_from_active_deactivates_first():
    with RecordingDriver({"watchdog_timeout": 30.0}) as driver:
        driver.configure()
        driver.activate()
    assert driver.calls == ["configure", "activate", "deactivate", "close"]
    assert driver.state is LifecycleState.FINALIZED


@pytest.mark.timeout(30)
def test_watchdog_commands_the_safe_value_and_latches_until_reactivated():
    # Long enough that a loaded machine pausing between activate() and write() stays inside it.
    driver = RecordingDriver({"watchdog_timeout": 1.0})
    driver.configure()
    driver.activate()
    driver.write(VelocityCommand(0.02))
    assert driver.safe_sent.wait(20.0)
    assert driver.commands[-1] == VelocityCommand(0.0)
    with pytest.raises(WatchdogExpired):
        driver.write(VelocityCommand(0.02))
    assert isinstance(WatchdogExpired("x"), DriverFault)
    driver.deactivate()
    driver.activate()
    driver.write(VelocityCommand(0.02))
    assert driver.commands[-1] == VelocityCommand(0.02)
    driver.close()


@pytest.mark.timeout(30)
def test_watchdog_stays_quiet_while_writes_keep_coming():
    driver = RecordingDriver({"watchdog_timeout": 30.0})
    driver.configure()
    driver.activate()
    for _ in range(50):
        driver.write(VelocityCommand(0.01))
    driver.deactivate()
    assert VelocityCommand(0.0) not in driver.commands
    driver.close()


@pytest.mark.parametrize("timeout", [0, -1.0, "fast", True, float("nan")])
def test_bad_watchdog_timeout_names_the_field(timeout):
    with pytest.raises(InputError, match="watchdog_timeout"):
        RecordingDriver({"watchdog_timeout": timeout})


def test_first_party_drivers_are_registered():
    assert {"epos2_rs232", "epos2_canopen"} <= set(available_drivers())


def test_unknown_driver_lists_the_installed_ones():
    with pytest.raises(InputError, match="driver = 'nifpga_legs'") as caught:
        load_driver("nifpga_legs", {})
    for name in available_drivers():
        assert name in caught.value.reason


def test_load_driver_returns_an_unconfigured_driver():
    config = {"port": "/dev/null", "screw_lead": 0.005, "encoder_counts": 2000, "max_velocity": 0.1}
    driver = load_driver("epos2_rs232", config)
    assert driver.state is LifecycleState.UNCONFIGURED


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("screw_lead", -0.005),
        ("encoder_counts", 2.5),
        ("mode", "torque"),
        ("node_id", 200),
        ("max_velocity", None),
    ],
)
def test_bad_epos2_config_names_field_and_value(field, value):
    config = {"port": "/dev/null", "screw_lead": 0.005, "encoder_counts": 2000, "max_velocity": 0.1}
    if value is None:
        del config[field]
    else:
        config[field] = value
    with pytest.raises(InputError, match=f"epos2_rs232.{field}"):
        load_driver("epos2_rs232", config)
