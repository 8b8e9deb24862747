"""A third party's strategy installed beside the project's breaks none of the project's checks,
and passes the conformance suite through the two lines the README shows.

The plugin is :mod:`tests.third_party`, put on the import path of the CLI (in this process)
and of the pytest processes below, and never on the test venv's. Notebook 02, whose
comparison goes over every installed strategy, runs with it installed in
``test_notebooks``.
"""

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from stewart_apc.cli import main
from tests.third_party import DISTRIBUTION, NAME, install

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]

# What the README's plugin section tells an author to write.
CONFORMANCE = """
from stewart_apc.testing import StrategyConformance


class TestCentred(StrategyConformance):
    strategy = "centred"
"""

# The author's quick loop: fewer examples than the suite's default.
CONFTEST = """
from hypothesis import settings

settings.register_profile("quick", max_examples=15, deadline=None)
settings.load_profile("quick")
"""


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """The environment of a process that sees the plugin installed."""
    site = install(tmp_path_factory.mktemp("site"))
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), str(ROOT)])}


def run(args, env, cwd=ROOT, timeout=600):
    return subprocess.run(
        [sys.executable, *args], capture_output=True, text=True, env=env, cwd=cwd, timeout=timeout
    )


def test_the_cli_lists_it_beside_the_projects_own(installed, monkeypatch, capsys):
    # In this process, its import path as the processes below have it: the entry points
    # are read again for a new state of the path (stewart_apc.plugins).
    for entry in reversed(installed["PYTHONPATH"].split(os.pathsep)):
        monkeypatch.syspath_prepend(entry)
    assert main(["strategies", "--json"]) == 0, capsys.readouterr().err
    listed = {s["name"]: s["distribution"] for s in json.loads(capsys.readouterr().out)}
    assert listed[NAME] == DISTRIBUTION
    assert {"incremental", "interval", "qp", "lp", "predictive"} <= set(listed)
    assert main(["strategies"]) == 0 and NAME in capsys.readouterr().out


def test_it_passes_the_conformance_suite_in_its_authors_project(installed, tmp_path):
    (tmp_path / "tests").mkdir()
    (tmp_path / "tests" / "test_centred.py").write_text(textwrap.dedent(CONFORMANCE))
    (tmp_path / "conftest.py").write_text(textwrap.dedent(CONFTEST))
    done = run(["-m", "pytest", "-q", "-p", "no:cacheprovider", "tests"], installed, tmp_path)
    assert done.returncode == 0, done.stdout[-3000:]
    assert " passed" in done.stdout and "failed" not in done.stdout


def test_the_projects_strategy_tests_pass_with_it_installed(installed):
    # The tests that go over every installed strategy: the registry, the listing and
    # every CLI choice of it (a choice naming a first-party strategy is run here already).
    done = run(
        [
            "-m",
            "pytest",
            "-v",
            "-p",
            "no:cacheprovider",
            "tests/test_preload_problem.py",
            "tests/test_cli_smoke.py",
            "-k",
            f"registered or {NAME} or (strategies and not compare) or light_names",
        ],
        installed,
    )
    assert done.returncode == 0, done.stdout[-3000:]
    ran = [line for line in done.stdout.splitlines() if NAME in line and "PASSED" in line]
    assert len(ran) >= 3, done.stdout[-3000:]
