"""A soak beside two busy processes: no leg below f_bt, no preload sign change.

The hold case and shear-x at ten times the paper's speed, 10 s each at 100 Hz, against the
simulated rig with patient sensors (tests/helpers.py: what a starved device does to a run
is the full soak's subject, ``benchmarks/soak_runtime.py``, at the rig file's own
timeouts), with two spinning interpreters on this 2-core machine.
"""

from pathlib import Path

import pytest
from stewart_apc_drivers.simulated_rig.process import SimulatedRig, simulation_spec
from stewart_apc_drivers.simulated_rig.soak import busy_neighbours, machine_floor, soak, steal_ms

from stewart_apc.runtime import SWITCH_INTERVAL
from stewart_apc.runtime.rig import rig_from_dict
from tests.helpers import SIM_RIG, patient

RIG = patient(SIM_RIG)
SECONDS = 10.0


@pytest.mark.soak
@pytest.mark.timeout(300)
def test_under_load_every_leg_stays_out_of_backlash():
    with busy_neighbours(2):
        rows = [
            soak(RIG, "hold", 1.0, 100.0, SECONDS),
            soak(RIG, "shear-x", 10.0, 100.0, SECONDS),
        ]
    for row in rows:
        print("soak", row)
        # What the soak is for: no leg in backlash, no pulling leg pushing, no oscillation,
        # for the whole run.
        assert row["outcome"] == "completed", row
        assert row["ticks"] + row["overruns"] == SECONDS * 100, row
        assert row["ticks_below_threshold"] == 0, row
        assert row["preload_sign_changes"] == 0, row
        assert row["oscillation_detections"] == 0, row
        assert row["devices_disabled"], row
        # the controller took the runtime's set-points, and none was forged or replayed
        counters = row["controller_counters"]
        assert counters["accepted"] > row["ticks"] / 2, counters
        assert counters["forged"] == counters["replayed"] == 0, counters


@pytest.mark.realtime
def test_the_machine_floor_sleeps_every_tick_and_orders_its_lateness():
    before = steal_ms()
    floor = machine_floor(200.0, 0.5, 1)
    after = steal_ms()
    assert floor["ticks"] == 100
    assert 0.0 <= floor["late_us_p99"] <= floor["late_us_max"]
    assert floor["ticks_late_over_5ms"] <= floor["ticks"]
    if before is not None and after is not None:
        # Steal is a counter since boot: it never goes back, and the floor's share of it
        # is within what the machine lost while it ran.
        assert after >= before
        assert 0 <= floor["steal_ms"] <= after - before + 10


@pytest.mark.realtime
@pytest.mark.timeout(60)
def test_the_simulated_rig_process_keeps_its_devices_from_holding_each_other_up():
    """A full collection of the rig process's start-up heap held the interpreter lock for
    longer than the load cell's stall timeout, silencing every simulated device; and at
    Python's default 5 ms switch interval one busy device thread could keep the lock from
    the others for as long. Read back from the running process: that heap is frozen, what
    is left is small, and the lock changes hands at the runtime's interval."""
    simulated = SimulatedRig(simulation_spec(rig_from_dict(SIM_RIG, "rigs/sim.toml")))
    try:
        state = simulated.state()
    finally:
        simulated.close()
    heap = state["heap"]
    assert heap["frozen"] > 50_000, heap
    assert heap["collected"] < 0.1 * heap["frozen"], heap
    assert state["process"]["switch_interval_s"] == SWITCH_INTERVAL, state["process"]


@pytest.mark.realtime
@pytest.mark.timeout(60)
def test_the_simulated_devices_take_no_part_of_the_real_time_budget():
    """Real-time beside a real-time loop, the devices' threads and the loop's asked for
    more than one CPU at 1 kHz, and the kernel stopped whichever CPU ran over its budget
    for about 50 ms: the device stalls that ended soak runs. Read back from the kernel for
    every thread of the running rig process: none is real-time, and the devices' threads
    have the highest ordinary priority."""
    rig = rig_from_dict(SIM_RIG, "rigs/sim.toml")
    assert rig.realtime_priority > 0
    simulated = SimulatedRig(simulation_spec(rig))
    try:
        process = simulated.state()["process"]
        threads = {}
        for task in Path(f"/proc/{process['pid']}/task").iterdir():
            stat = (task / "stat").read_text()
            fields = stat[stat.rindex(")") + 2 :].split()
            threads[int(task.name)] = (int(fields[38]), int(fields[16]))  # policy, nice
    finally:
        simulated.close()
    assert all(policy == 0 for policy, _ in threads.values()), threads
    if process["scheduling"] == "nice -20":
        # the main thread, the controller, the EPOS2's and the load cell's
        assert sum(nice == -20 for _, nice in threads.values()) >= 4, threads
    else:
        assert process["scheduling"].startswith("nice -20 refused"), process
    assert process["cpu_s"] > 0, process
