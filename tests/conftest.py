"""Fixtures every test module shares, the hypothesis profiles and the suite's lanes.

Lanes are markers (registered in pyproject.toml): ``realtime`` runs the runtime or the
simulated rig in real time, ``soak`` does so beside busy neighbour processes, ``notebook``
executes a notebook, ``browser`` drives headless Chromium, ``slow`` takes more than a few
seconds of CPU. ``make test`` runs every lane under pytest-xdist, with the ``realtime``
and ``soak`` tests in two groups, each on one worker and one test at a time: so at most
two real-time runs share the machine, and the soak's busy neighbours never meet the tune,
whose identification they would bias (the tune and the soak share a group). The two
groups mostly wait on real time, so ``make test`` gives them two workers of their own
beside the two that share the CPU-bound lanes. ``make test-fast`` leaves out every lane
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

#: The real-time groups, by test module; a module not named here is in the second.
REALTIME_GROUPS = {
    "test_tune_rig": "realtime-a",
    "test_soak": "realtime-a",
    "test_preflight": "realtime-a",
    "test_run_output": "realtime-a",
    "test_simulators_agree": "realtime-a",
    "test_view_browser": "realtime-a",
}

settings.register_profile(
    "ci", derandomize=True, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile("dev", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "dev"))


def pytest_collection_modifyitems(items):
    for item in items:
        if item.get_closest_marker("realtime") or item.get_closest_marker("soak"):
            group = REALTIME_GROUPS.get(item.module.__name__.rsplit(".", 1)[-1], "realtime-b")
            item.add_marker(pytest.mark.xdist_group(group))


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
