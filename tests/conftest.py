"""Fixtures every test module shares, the hypothesis profiles and the suite's lanes.

Lanes are markers (registered in pyproject.toml): ``realtime`` runs the runtime or the
simulated rig in real time, ``soak`` does so beside busy neighbour processes, ``notebook``
executes a notebook, ``browser`` drives headless Chromium, ``slow`` takes more than a few
seconds of CPU. ``make test`` runs every lane under pytest-xdist, with the ``realtime``
and ``soak`` tests in one group (one worker, one at a time), so that no two real-time runs
and no busy neighbours of a soak share the machine with each other (two groups side by
side ran no faster on two cores, where the suite is bound by CPU, and two of four full
runs then failed on a starved simulated device); ``make test-fast`` leaves out every lane
but the plain one.

Hypothesis: the ``ci`` profile (what ``make test`` loads) is derandomised, so a red run is
the same red on rerun; neither profile has a deadline, since a busy machine makes any
per-example time budget a coin toss.
"""

import os

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

from stewart_apc.model.platform_files import load_platform

REALTIME_GROUP = "realtime"

settings.register_profile(
    "ci", derandomize=True, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile("dev", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "dev"))


def pytest_collection_modifyitems(items):
    for item in items:
        if item.get_closest_marker("realtime") or item.get_closest_marker("soak"):
            item.add_marker(pytest.mark.xdist_group(REALTIME_GROUP))


@pytest.fixture(scope="session", params=["paper-upper", "paper-inner"])
def platform(request):
    return load_platform(request.param)


@pytest.fixture(scope="session")
def upper():
    return load_platform("paper-upper")


@pytest.fixture(scope="session")
def inner():
    return load_platform("paper-inner")


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)
