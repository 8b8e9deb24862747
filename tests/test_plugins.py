"""One entry-point loader for every plugin group, with one policy for a name several
distributions declare.

The distributions are written here as ``.dist-info`` folders on a temporary ``sys.path``
entry, which is how an installed wheel looks to ``importlib.metadata``: they are seen by
this process only, and nothing is installed into the environment.
"""

import shutil
import subprocess
import sys
from decimal import Decimal

import pytest

from stewart_apc.cli.strategies import installed_strategies
from stewart_apc.drivers import available_drivers, load_driver
from stewart_apc.drivers.registry import driver_class
from stewart_apc.errors import InputError
from stewart_apc.plugins import load_plugin, plugin_entry_points, plugin_names
from stewart_apc.preload.registry import available_strategies, describe_strategies, load_strategy

DRIVERS = "stewart_apc.drivers"
STRATEGIES = "stewart_apc.strategies"
GROUP = "stewart_apc.tests_widgets"

DRIVER_MODULE = '''\
from stewart_apc.drivers.base import Driver


class Twin(Driver):
    """A driver class that is never configured: only its registration is under test."""
'''

STRATEGY_MODULE = """\
from stewart_apc.preload.problem import Strategy


class Twin(Strategy):
    name = "twin"
    summary = "a strategy that two distributions both call twin"

    def solve(self, problem):
        raise NotImplementedError
"""


def distribution(root, name, group, entries, modules=None):
    """A distribution ``name`` under ``root`` declaring ``entries`` (name -> target) in
    ``group``, with the flat ``modules`` (module name -> source) beside it."""
    info = root / f"{name.replace('-', '_')}-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 1.0\n")
    lines = "".join(f"{key} = {target}\n" for key, target in entries.items())
    (info / "entry_points.txt").write_text(f"[{group}]\n{lines}")
    for module, source in (modules or {}).items():
        (root / f"{module}.py").write_text(source)


@pytest.fixture
def site(tmp_path, monkeypatch):
    """A fresh ``sys.path`` entry to install fake distributions into."""
    monkeypatch.syspath_prepend(str(tmp_path))
    return tmp_path


@pytest.fixture
def twin_drivers(site):
    modules = {"apc_twin_driver_a": DRIVER_MODULE, "apc_twin_driver_b": DRIVER_MODULE}
    distribution(site, "apc-twin-driver-a", DRIVERS, {"twin": "apc_twin_driver_a:Twin"}, modules)
    distribution(site, "apc-twin-driver-b", DRIVERS, {"twin": "apc_twin_driver_b:Twin"})
    return site


@pytest.fixture
def twin_strategies(site):
    modules = {"apc_twin_a": STRATEGY_MODULE, "apc_twin_b": STRATEGY_MODULE}
    distribution(site, "apc-twin-a", STRATEGIES, {"twin": "apc_twin_a:Twin"}, modules)
    distribution(site, "apc-twin-b", STRATEGIES, {"twin": "apc_twin_b:Twin"})
    return site


def test_a_driver_two_distributions_declare_is_refused_naming_both(twin_drivers):
    assert available_drivers().count("twin") == 1
    with pytest.raises(InputError) as caught:
        driver_class("twin")
    assert caught.value.field == "driver" and caught.value.value == "twin"
    assert "apc-twin-driver-a" in caught.value.reason
    assert "apc-twin-driver-b" in caught.value.reason
    with pytest.raises(InputError, match="several distributions"):
        load_driver("twin", {})


def test_a_strategy_two_distributions_declare_is_refused_naming_both(twin_strategies):
    assert available_strategies().count("twin") == 1
    with pytest.raises(InputError) as caught:
        load_strategy("twin")
    assert caught.value.field == "strategy"
    assert "apc-twin-a" in caught.value.reason and "apc-twin-b" in caught.value.reason


def test_the_list_shows_every_distribution_that_declares_a_strategy(twin_strategies):
    described = [s.distribution for s in describe_strategies() if s.name == "twin"]
    listed = [s.distribution for s in installed_strategies() if s.name == "twin"]
    assert described == listed and sorted(listed) == ["apc-twin-a", "apc-twin-b"]


def test_the_same_target_declared_twice_counts_once(site):
    target = {"twin": "apc_twin_driver_a:Twin"}
    distribution(site, "apc-twin-driver-a", DRIVERS, target, {"apc_twin_driver_a": DRIVER_MODULE})
    distribution(site, "apc-twin-driver-copy", DRIVERS, target)
    assert len(plugin_entry_points(DRIVERS)["twin"]) == 1
    assert driver_class("twin").__module__ == "apc_twin_driver_a"


def test_an_unknown_name_lists_the_installed_ones(site):
    distribution(
        site, "apc-widgets", GROUP, {"gear": "fractions:Fraction", "cog": "decimal:Decimal"}
    )
    assert plugin_names(GROUP) == ["cog", "gear"]
    with pytest.raises(InputError) as caught:
        load_plugin(GROUP, "sprocket", "machine.widget")
    assert caught.value.field == "machine.widget"
    assert caught.value.reason == "unknown widget; installed: cog, gear"


def test_a_distribution_installed_or_removed_after_a_look_is_seen_at_the_next(site):
    # The groups are read once per state of the path: installing into a folder already on
    # it, or removing from it, is a new state.
    assert plugin_names(GROUP) == []
    distribution(site, "apc-widgets", GROUP, {"gear": "fractions:Fraction"})
    assert plugin_names(GROUP) == ["gear"]
    shutil.rmtree(site / "apc_widgets-1.0.dist-info")
    assert plugin_names(GROUP) == []


def test_an_entry_point_of_the_wrong_kind_is_refused(site):
    distribution(site, "apc-widgets", GROUP, {"gear": "fractions:Fraction"})
    assert load_plugin(GROUP, "gear", "widget").__name__ == "Fraction"
    with pytest.raises(InputError, match="is not a Decimal subclass"):
        load_plugin(GROUP, "gear", "widget", Decimal)
    distribution(site, "apc-not-a-driver", DRIVERS, {"fraction": "fractions:Fraction"})
    with pytest.raises(InputError, match="fractions:Fraction is not a Driver subclass"):
        driver_class("fraction")


def test_listing_strategies_imports_no_solver():
    # The plugins' package itself is imported to find its modules; none of them is.
    heavy = "('scipy', 'numba', 'qpsolvers', 'highspy', 'stewart_apc_strategies.')"
    code = (
        "import sys, stewart_apc.cli.strategies as s; s.installed_strategies(); "
        f"print(sorted(m for m in sys.modules if m.startswith({heavy})))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"
