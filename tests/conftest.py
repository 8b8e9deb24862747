import numpy as np
import pytest

from stewart_apc.model.platform_files import load_platform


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
