"""A third party's strategy installed beside the project's breaks none of the project's checks,
and passes the conformance suite through the two lines the README shows.

The plugin is a distribution made here: a module and its ``.dist-info`` (metadata and the
``stewart_apc.strategies`` entry point) in a folder put on ``PYTHONPATH``, which every
process below sees (the CLI, pytest, the notebook's kernel) and the test venv never does.
Its strategy is a fair one: the preload that keeps every leg furthest inside the safe zone.
"""

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

from tests.test_notebooks import check_preload_optimisation, closing_summary

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
NAME, DISTRIBUTION = "centred", "apc-centred"

MODULE = '''
"""The preload that keeps every leg furthest inside the safe zone of Eq. 18."""

import time
from functools import partial

import highspy
import numpy as np

from stewart_apc.preload import Status, Strategy, least_violating_preload, quiet_highs, safe_margin


def solve_lp(highs, program):
    """A LinearProgram of the core, its rows dense, through HiGHS; None when infeasible."""
    highs.clearModel()
    n, k = len(program.cost), len(program.rows)
    lower = np.maximum(program.lower, -highs.inf)
    highs.addCols(n, program.cost, lower, np.minimum(program.upper, highs.inf), 0, [], [], [])
    starts = np.arange(0, n * k, n, dtype=np.int32)
    columns = np.tile(np.arange(n, dtype=np.int32), k)
    rows = np.ravel(program.rows)
    highs.addRows(k, np.full(k, -highs.inf), program.rhs, n * k, starts, columns, rows)
    highs.run()
    if highs.getModelStatus() != highspy.HighsModelStatus.kOptimal:
        return None
    return np.array(highs.getSolution().col_value)


class CentredPreload(Strategy):
    name = "centred"
    summary = "the preload keeping every leg furthest inside the safe zone (an LP, any m)"

    def __init__(self):
        self.highs = quiet_highs()

    def solve(self, problem):
        started = time.perf_counter()
        window = problem.uses_step_limit(self.step_limit_default)
        x = self.centre(problem, window)
        if safe_margin(problem.leg_forces(x).tolist(), problem) >= 0:
            status = Status.SAFE
        elif window and safe_margin(
            problem.leg_forces(self.centre(problem, False)).tolist(), problem
        ) >= 0:
            status = Status.DANGER
        else:
            status = Status.INFEASIBLE
        return problem.solution(x, status, self.name, started)

    def centre(self, problem, window):
        solve = partial(solve_lp, self.highs)
        return least_violating_preload(problem, window, solve) * problem.limits.max_force
'''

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
    site = tmp_path_factory.mktemp("site")
    (site / "apc_centred.py").write_text(textwrap.dedent(MODULE))
    info = site / "apc_centred-0.1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(
        f"Metadata-Version: 2.1\nName: {DISTRIBUTION}\nVersion: 0.1.0\nRequires-Dist: stewart-apc\n"
    )
    (info / "entry_points.txt").write_text(
        f"[stewart_apc.strategies]\n{NAME} = apc_centred:CentredPreload\n"
    )
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), str(ROOT)])}


def run(args, env, cwd=ROOT, timeout=600):
    return subprocess.run(
        [sys.executable, *args], capture_output=True, text=True, env=env, cwd=cwd, timeout=timeout
    )


def test_the_cli_lists_it_beside_the_projects_own(installed):
    done = run(["-m", "stewart_apc", "strategies", "--json"], installed)
    assert done.returncode == 0, done.stderr
    listed = {s["name"]: s["distribution"] for s in json.loads(done.stdout)}
    assert listed[NAME] == DISTRIBUTION
    assert {"incremental", "interval", "qp", "lp", "predictive"} <= set(listed)
    table = run(["-m", "stewart_apc", "strategies"], installed)
    assert table.returncode == 0 and NAME in table.stdout, table.stderr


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


@pytest.mark.notebook
def test_notebook_02_keeps_its_claims_on_the_projects_strategies(installed, monkeypatch):
    # The notebook's kernel inherits this process's environment.
    monkeypatch.setenv("PYTHONPATH", installed["PYTHONPATH"])
    notebooks = ROOT / "notebooks"
    nb = nbformat.read(notebooks / "02_preload_optimisation.ipynb", as_version=4)
    NotebookClient(
        nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(notebooks)}}
    ).execute()
    listing = "".join(
        o.get("text", "") for c in nb.cells for o in c.get("outputs", []) if "text" in o
    )
    assert DISTRIBUTION in listing  # the plugin was seen, and listed
    summary = closing_summary(nb)
    check_preload_optimisation(summary)
    assert NAME not in summary["violations"]
