"""Load cell: frame layouts, calibration and tare, stall and malformed-frame faults."""

import contextlib
import time

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from stewart_apc_drivers.loadcell.driver import SensorStalled, Tare
from stewart_apc_drivers.loadcell.frames import FrameParser, encode_frame, parse_layout
from stewart_apc_drivers.loadcell.sim import LoadCellPeer

from stewart_apc.drivers import (
    ChecksumError,
    ConnectionLost,
    DriverFault,
    ProtocolError,
    load_driver,
)
from stewart_apc.errors import InputError

LAYOUTS = {
    "binary": {"format": "binary"},
    "binary-i16-big-xor": {
        "format": "binary",
        "header": [0x55],
        "count_type": "i16",
        "byte_order": "big",
        "checksum": "xor8",
        "counter": False,
    },
    "ascii": {"format": "ascii"},
}
counts = st.tuples(*[st.integers(-32768, 32767)] * 6)

# A calibration with cross-talk, as an AMTI sheet has: off-diagonal terms of a few percent.
CALIBRATION = np.diag([0.02, 0.02, 0.05, 0.001, 0.001, 0.0005])
CALIBRATION[0, 1] = CALIBRATION[1, 0] = 0.0008
CALIBRATION[3, 4] = 0.00004
WRENCH = np.array([12.0, -30.0, 480.0, 1.5, -2.0, 0.7])
WAIT = 10.0


@pytest.mark.parametrize("name", sorted(LAYOUTS))
@given(frames=st.lists(counts, min_size=1, max_size=8), split=st.integers(1, 40))
def test_frames_parse_back_whatever_the_byte_boundaries(name, frames, split):
    layout = parse_layout(LAYOUTS[name], "layout")
    stream = b"".join(encode_frame(layout, f, i) for i, f in enumerate(frames))
    parser = FrameParser(layout)
    parsed = []
    for start in range(0, len(stream), split):
        parsed += parser.feed(stream[start : start + split])
    assert parsed == frames and parser.bad == 0


@pytest.mark.parametrize("name", sorted(LAYOUTS))
def test_parser_resynchronises_after_garbage_and_counts_it(name):
    layout = parse_layout(LAYOUTS[name], "layout")
    good = encode_frame(layout, (1, 2, 3, 4, 5, 6))
    bad = bytearray(good)
    bad[-3] ^= 0x5A
    if name == "ascii":
        bad = b"#" + bytes(bad)
    parser = FrameParser(layout)
    assert parser.feed(bytes(bad) + good) == [(1, 2, 3, 4, 5, 6)]
    assert parser.bad >= 1


def test_layout_errors_name_the_field():
    with pytest.raises(InputError, match="layout.format"):
        parse_layout({"format": "json"}, "layout")
    with pytest.raises(InputError, match="layout.checksum"):
        parse_layout({"format": "binary", "checksum": "md5"}, "layout")
    with pytest.raises(InputError, match="layout.separator"):
        parse_layout({"format": "ascii", "separator": "-"}, "layout")


def test_calibration_must_be_a_regular_six_by_six():
    with pytest.raises(InputError, match="calibration"):
        load_driver("loadcell_serial", {"port": "/dev/null", "calibration": [[1.0] * 6] * 6})
    with pytest.raises(InputError, match="scale"):
        load_driver("loadcell_serial", {"port": "/dev/null", "scale": [1.0] * 5})


@pytest.fixture(params=sorted(LAYOUTS))
def peer(request):
    layout = parse_layout(LAYOUTS[request.param], "layout")
    peer = LoadCellPeer(lambda: WRENCH, layout, CALIBRATION, seed=3)
    peer.table = LAYOUTS[request.param]
    yield peer
    peer.close()


def make_driver(peer, **overrides):
    config = {
        "port": peer.port,
        "calibration": CALIBRATION.tolist(),
        "layout": peer.table,
        "stall_timeout": 0.5,
        "watchdog_timeout": 30.0,
    }
    config.update(overrides)
    return load_driver("loadcell_serial", config)


@pytest.fixture
def configured(peer):
    driver = make_driver(peer)
    driver.configure()
    yield driver
    with contextlib.suppress(DriverFault):
        driver.close()


def collect(driver, n):
    readings, last = [], -1
    deadline = time.monotonic() + WAIT
    while len(readings) < n and time.monotonic() < deadline:
        reading = driver.read()
        if reading.frames != last:
            readings.append(reading.wrench)
            last = reading.frames
        time.sleep(0.002)
    return np.array(readings)


def first_fresh_reading(driver):
    """The first reading once frames flow again; a stall past ``WAIT`` is raised."""
    deadline = time.monotonic() + WAIT
    while True:
        try:
            return driver.read()
        except SensorStalled:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.01)


@pytest.mark.timeout(60)
def test_counts_through_the_calibration_give_the_wrench_within_the_noise(configured):
    readings = collect(configured, 60)
    assert len(readings) == 60
    bound = np.array([6.0, 6.0, 6.0, 0.3, 0.3, 0.3])
    # Each reading within the peer's noise (plus a count's rounding), the mean much closer.
    assert np.all(np.abs(readings - WRENCH) <= bound + np.abs(CALIBRATION).sum(axis=1))
    assert np.all(np.abs(readings.mean(axis=0) - WRENCH) < bound / 2)


@pytest.mark.timeout(60)
def test_activate_tares_the_present_wrench_to_zero(configured):
    configured.activate()
    readings = collect(configured, 40)
    assert np.all(np.abs(readings.mean(axis=0)) < np.array([3.0, 3.0, 3.0, 0.15, 0.15, 0.15]))
    configured.write(Tare(0))  # keeps the offset
    assert np.all(np.abs(collect(configured, 10).mean(axis=0)) < 6.0)


@pytest.mark.timeout(60)
def test_a_stalled_stream_is_a_sensor_stall(configured, peer):
    configured.read()
    peer.inject(stall=True)
    # A frame already on its way when the switch flips still arrives: read until stalled.
    with pytest.raises(SensorStalled, match="no good frame"):
        deadline = time.monotonic() + WAIT
        while time.monotonic() < deadline:
            configured.read()
            time.sleep(0.01)
    peer.inject(stall=False)
    assert first_fresh_reading(configured) is not None
    assert len(collect(configured, 3)) == 3


@pytest.mark.timeout(60)
def test_a_run_of_malformed_frames_is_a_typed_fault(configured, peer):
    peer.inject(corrupt=20)
    with pytest.raises((ChecksumError, ProtocolError)):
        deadline = time.monotonic() + WAIT
        while time.monotonic() < deadline:
            configured.read()
            time.sleep(0.002)


@pytest.mark.timeout(60)
def test_a_stream_in_another_layout_fails_configure(peer):
    other = {"format": "ascii"} if peer.table["format"] == "binary" else {"format": "binary"}
    driver = make_driver(peer, layout=other, stall_timeout=0.05)
    with pytest.raises((SensorStalled, ProtocolError, ChecksumError)):
        driver.configure()


def test_a_port_that_does_not_exist_is_connection_lost():
    driver = load_driver("loadcell_serial", {"port": "/dev/does-not-exist", "scale": [1.0] * 6})
    with pytest.raises(ConnectionLost, match="does-not-exist"):
        driver.configure()
