"""Every notebook runs top to bottom, headless, and its closing summary shows the paper's
result: the last code cell prints one JSON object, checked here against the paper's figures.

The notebooks' prose about their own numbers is printed by the cells that compute them,
after asserts on each comparison it makes, so a notebook whose text and numbers disagree
stops with an error here. They are committed without outputs: outputs hold solve times that
change on every run and a few megabytes of inlined viewer pages, and a committed output
cannot be checked against the code that made it, while this test re-executes every cell.
"""

import contextlib
import io
import json
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

from stewart_apc.cli import main
from tests.third_party import DISTRIBUTION, NAME, install

pytestmark = pytest.mark.notebook

NOTEBOOKS = Path(__file__).resolve().parent.parent / "notebooks"
PATHS = sorted(NOTEBOOKS.glob("*.ipynb"))
CELL_TIMEOUT_S = 300.0  # a hung cell, not a budget: a busy machine takes what it takes


def check_distribution_efficiency(s):
    # Table 3: the inner leg keeps every translation above 0.09; the upper leg needs x and y
    # translation restricted, and keeps z translation at 0.18 over the full range.
    assert s["paper-inner"]["tx"] > 0.09
    assert s["paper-inner"]["tz"] == pytest.approx(0.18, abs=0.01)
    assert {"tx", "ty"} <= set(s["restricted"]["paper-upper"])
    assert not {"tx", "ty", "tz"} & set(s["restricted"]["paper-inner"])
    # Table 3's lowest ratios print exactly as `stewart-apc efficiency --table` prints them.
    for name, printed in s["table_3_printed"].items():
        assert cli_table_3(name) == printed, name


def cli_table_3(platform: str) -> dict[str, str]:
    """The lowest |ratio| column of `stewart-apc efficiency --platform ... --table`, by axis."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["efficiency", "--platform", platform, "--table"]) == 0
    rows = [
        line.strip("│ ").split("│") for line in out.getvalue().splitlines() if line.startswith("│")
    ]
    return {cells[0].strip(): cells[-1].strip() for cells in rows}


def check_preload_optimisation(s):
    # Figs. 10, 11: peaks near 1.2 kN and 0.65 kN, legs never below the 80 N edge.
    assert s["fig10_peak_N"] == pytest.approx(1200, rel=0.05)
    assert s["fig11_peak_N"] == pytest.approx(650, rel=0.05)
    assert s["min_leg_force_N"] >= 80.0 - 0.01
    assert set(s["violations"]) >= {"incremental", "interval", "qp", "lp"}
    assert not any(s["violations"].values())


def check_force_control(s):
    # Fig. 12: about 45 N on the redundant leg, about 8 N on legs 1-6.
    assert 30 < s["max_error_N"] < 70
    assert s["max_leg_error_N"] < 15
    assert s["stable"]
    assert 0.5 < s["bandwidth_hz"] < 3.0


def check_backlash_experiment(s):
    # Table 7 from the committed calibration: the APC column within a factor 2 of the
    # paper's (the fit), every leg one sign and its nut on its flank, the paper's loads;
    # under the dead mass nuts leave their flanks and the loaded axes track worse, but by
    # less than the paper's, so fewer than 4 of 6 rows agree under any mechanism; the
    # model's f_bt below the paper's 70 and 80 N, reaching them only with 65 N of friction.
    assert s["apc_max_factor_from_paper"] < 2.0
    assert s["apc_max_rms_um"] < 6.0 and s["apc_max_rms_arcsec"] < 5.0
    assert s["apc_sign_changes"] == 0
    assert s["apc_contact_openings"] == 0
    assert s["apc_min_leg_force_N"] > 40.0
    assert s["max_load"]["shear-x"] == pytest.approx(100.0, rel=0.02)
    assert s["dmp_contact_openings"]["compression-z"] > 0
    assert all(0.95 <= s["ratios"][n] < s["paper_ratios"][n] for n in s["ratios"])
    assert max(s["mechanisms_agreeing"].values()) < 4
    assert s["f_bt_N"] < min(s["paper_f_bt_N"])
    assert 65.0 < s["f_bt_with_65_N_friction"] < 90.0


def check_meshcat_tour(s):
    # The optimum puts the weakest leg on Eq. 18's edge: 10 N more is safe, 25 N less is in
    # the danger zone; the initial 100 N leaves legs outside Eq. 1, the optimiser's run never.
    assert set(s["zones"]["optimum + 10 N"]) == {"safe"}
    assert s["zones"]["optimum - 25 N"].count("danger") == 1
    assert "outside" in s["zones"]["initial"]
    assert s["replay_zone_counts"]["outside"] == 0
    assert s["what_if_zone_counts"]["danger"] > 0
    assert min(s["html_bytes"].values()) > 100_000


def check_strategy_plugin(s):
    assert s["run_max_gap_N"] < 0.05
    assert s["violations"] == {"lowest-safe": 0, "interval": 0}
    # Timed warm: the closed form's warm median, not its first (compiling) call.
    first, warm = s["one_tick_us_first_call"], s["one_tick_us_median"]
    assert warm["interval"] < warm["lowest-safe"]
    assert warm["interval"] < first["interval"]


def check_redundant_leg_design(s):
    # Table 3's ranking (inner above upper), a found placement beating both, and the octapod
    # through the optimisation simulation: no violations, less preload than the inner leg.
    assert s["paper_upper_measure"] < 0 < s["paper_inner_measure"]
    assert s["found_measure"] > s["paper_inner_measure"]
    assert s["found_peak_N"] < s["paper_inner_peak_N"]
    assert s["octapod_margin_N"] > s["inner_margin_N"]
    assert s["violations"] == {"paper-inner": 0, "octapod": 0}
    assert s["simulated_peak_N"]["octapod"] < s["simulated_peak_N"]["paper-inner"]


CHECKS = {
    "01_distribution_efficiency": check_distribution_efficiency,
    "02_preload_optimisation": check_preload_optimisation,
    "03_force_control": check_force_control,
    "04_backlash_experiment": check_backlash_experiment,
    "05_meshcat_tour": check_meshcat_tour,
    "06_writing_a_strategy_plugin": check_strategy_plugin,
    "07_redundant_leg_design": check_redundant_leg_design,
}


def closing_summary(nb) -> dict:
    last = [c for c in nb.cells if c.cell_type == "code"][-1]
    text = "".join(o.get("text", "") for o in last.outputs if o.output_type == "stream")
    return json.loads(text.strip().splitlines()[-1])


@pytest.mark.timeout(3 * CELL_TIMEOUT_S)
@pytest.mark.parametrize("path", PATHS, ids=[p.stem for p in PATHS])
def test_notebook_runs_and_shows_the_papers_result(path, tmp_path, monkeypatch):
    if path.stem == "02_preload_optimisation":
        # Its comparison goes over every installed strategy: run it with a third party's
        # installed beside the project's (the kernel inherits this environment).
        monkeypatch.setenv("PYTHONPATH", str(install(tmp_path)))
    nb = nbformat.read(path, as_version=4)
    NotebookClient(
        nb,
        timeout=CELL_TIMEOUT_S,
        kernel_name="python3",
        resources={"metadata": {"path": str(NOTEBOOKS)}},
    ).execute()
    errors = [o for c in nb.cells for o in c.get("outputs", []) if o.output_type == "error"]
    assert not errors
    summary = closing_summary(nb)
    CHECKS[path.stem](summary)
    if path.stem == "02_preload_optimisation":
        # The plugin was seen and listed, and the claims stay the project's strategies'.
        listing = "".join(o.get("text", "") for c in nb.cells for o in c.get("outputs", []))
        assert DISTRIBUTION in listing
        assert NAME not in summary["violations"]


def test_every_notebook_is_checked_and_committed_without_outputs():
    assert {p.stem for p in PATHS} == set(CHECKS)
    for path in PATHS:
        nb = nbformat.read(path, as_version=4)
        code = [c for c in nb.cells if c.cell_type == "code"]
        assert all(not c.outputs and c.execution_count is None for c in code), path.name
