"""A third party's preload strategy, installed as a distribution: a module and its
``.dist-info`` (metadata and the ``stewart_apc.strategies`` entry point) in a folder put on
``PYTHONPATH``, which every process given that environment sees (the CLI, pytest, a
notebook's kernel) and the test venv never does. Its strategy is a fair one: the preload
that keeps every leg furthest inside the safe zone.
"""

import textwrap
from pathlib import Path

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


def install(site: Path) -> Path:
    """Write the distribution into ``site`` (a folder to put on ``PYTHONPATH``)."""
    (site / "apc_centred.py").write_text(textwrap.dedent(MODULE))
    info = site / "apc_centred-0.1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(
        f"Metadata-Version: 2.1\nName: {DISTRIBUTION}\nVersion: 0.1.0\nRequires-Dist: stewart-apc\n"
    )
    (info / "entry_points.txt").write_text(
        f"[stewart_apc.strategies]\n{NAME} = apc_centred:CentredPreload\n"
    )
    return site
