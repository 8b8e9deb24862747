"""Platforms with two and three redundant legs through the simulations and the CLI: the
optimisation simulation carries one preload column per leg, and what models one redundant
leg (force tracking, the experiment) refuses them by name."""

import json
import re
from pathlib import Path

import numpy as np
import pytest

from stewart_apc.cli import main
from stewart_apc.errors import InputError
from stewart_apc.model.platform_files import load_platform
from stewart_apc.model.trajectories import EXPERIMENT_CASES, OPTIMISATION_CASES
from stewart_apc.preload.registry import load_strategy
from stewart_apc.sim.experiment import simulate_experiment
from stewart_apc.sim.force_tracking import simulate_force_tracking
from stewart_apc.sim.optimisation import simulate_optimisation
from stewart_apc.timeseries import read_columns
from tests.data import THREE_LEGS, TWO_UPPER, spec_id

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
@pytest.mark.parametrize("strategy", ["qp", "lp"])
@pytest.mark.parametrize("case", list(OPTIMISATION_CASES))
def test_two_redundant_legs_keep_every_leg_backlash_free_in_every_case(strategy, case):
    platform = load_platform(TWO_UPPER)
    run = simulate_optimisation(platform, OPTIMISATION_CASES[case], load_strategy(strategy))
    assert run.preload.shape == (len(run.t), 2)
    assert run.violations.sum() == 0
    assert set(run.status) == {"optimal"}
    # the legs feel the affine model at the preloads the strategy chose, both of them
    assert np.abs(run.preload).min(axis=0).min() >= platform.limits.redundant_min - 1e-6


@pytest.mark.slow
def test_cli_runs_three_redundant_legs_with_a_column_per_preload(tmp_path, capsys):
    out = tmp_path / "run.csv"
    # At 10 Hz (301 ticks): every tick of every case at 100 Hz is the two-leg test's above.
    argv = ["simulate", "optimisation", "--platform", THREE_LEGS, "--strategy", "qp"]
    assert main([*argv, "--rate", "10", "--json", "--out", str(out)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["violations"] == 0 and summary["infeasible_ticks"] == 0
    cols = read_columns(out)
    assert [c for c in cols if re.fullmatch(r"preload_\d_N", c)] == [
        f"preload_{j}_N" for j in (1, 2, 3)
    ]
    peak = max(np.abs(cols[f"preload_{j}_N"]).max() for j in (1, 2, 3))
    assert peak == pytest.approx(summary["max_preload"], abs=1e-3)
    # the viewer replays that log with all three preloads
    page = tmp_path / "view.html"
    assert main(["view", "--platform", THREE_LEGS, "--log", str(out), "--html", str(page)]) == 0
    assert page.stat().st_size > 10_000


@pytest.mark.parametrize("strategy", ["interval", "incremental"])
def test_cli_names_the_one_leg_strategy_and_m_it_cannot_solve(strategy, capsys):
    argv = ["simulate", "optimisation", "--platform", TWO_UPPER, "--strategy", strategy]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert f"the {strategy} strategy handles one redundant leg (m = 1)" in err
    assert "m = 2" in err


@pytest.mark.parametrize("spec", [TWO_UPPER, THREE_LEGS], ids=spec_id)
def test_force_tracking_and_experiment_refuse_several_redundant_legs(spec):
    platform = load_platform(spec)
    m = platform.n_redundant
    with pytest.raises(InputError, match=f"force-tracking simulation .* has m = {m}"):
        simulate_force_tracking(platform, OPTIMISATION_CASES["shear-x"], load_strategy("qp"))
    with pytest.raises(InputError, match=f"experiment simulation .* has m = {m}"):
        simulate_experiment(platform, next(iter(EXPERIMENT_CASES.values())))


@pytest.mark.parametrize("simulation", ["force-control", "experiment"])
def test_cli_refuses_one_leg_simulations_of_a_two_leg_platform(simulation, capsys):
    assert main(["simulate", simulation, "--platform", TWO_UPPER]) == 2
    err = capsys.readouterr().err
    assert "models one redundant leg (m = 1); this platform has m = 2" in err


def test_the_runtime_refuses_a_rig_with_several_redundant_legs(tmp_path, capsys):
    rig = tmp_path / "rig.toml"
    text = (ROOT / "rigs" / "sim.toml").read_text()
    rig.write_text(re.sub(r'^platform = ".*"$', f'platform = "{TWO_UPPER}"', text, flags=re.M))
    assert f'platform = "{TWO_UPPER}"' in rig.read_text()
    assert main(["run", "--config", str(rig), "--check"]) == 2
    err = capsys.readouterr().err
    assert "the runtime models one redundant leg (m = 1); this platform has m = 2" in err


def test_efficiency_names_the_redundant_leg_its_ratios_are_per_newton_of(capsys):
    args = ["efficiency", "--platform", TWO_UPPER, "--axis", "tx", "--from", "-10", "--to", "10"]
    assert main([*args, "--step", "10", "--json", "--leg", "8"]) == 0
    eighth = json.loads(capsys.readouterr().out)
    assert main([*args, "--step", "10", "--json"]) == 0
    seventh = json.loads(capsys.readouterr().out)
    assert (eighth["redundant_leg"], seventh["redundant_leg"]) == (8, 7)
    # the mirrored pair: leg 8's ratios at +x are leg 7's at -x, legs mirrored too
    assert eighth["points"][0]["ratios"] != seventh["points"][0]["ratios"]
    assert main([*args, "--step", "10", "--leg", "9"]) == 2
    assert "must name a redundant leg of" in capsys.readouterr().err
