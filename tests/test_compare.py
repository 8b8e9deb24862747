import json

from stewart_apc.cli import main
from stewart_apc.sim.comparison import compare_strategies


def test_exact_optima_cost_no_more_than_the_incremental_search(upper):
    rows = {
        (r.strategy, r.case): r
        for r in compare_strategies(upper, ["interval", "incremental"], ["shear-x", "bending-y"])
    }
    for case in ("shear-x", "bending-y"):
        exact, search = rows["interval", case], rows["incremental", case]
        assert exact.violations == search.violations == 0
        # The interval optimum minimises Eq. 16 every tick, so its integral is the smaller.
        assert exact.total_cost_Ns <= search.total_cost_Ns
        # The incremental search moves at most d per tick when safe: the smoother preload.
        assert search.smoothness_N_per_s <= exact.smoothness_N_per_s


def test_cli_compare_json(capsys):
    assert main(["compare", "--strategies", "interval", "--cases", "torsion-z", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["rows"][0]["case"] == "torsion-z" and data["rows"][0]["violations"] == 0


def test_cli_compare_unknown_case(capsys):
    assert main(["compare", "--cases", "shear-q"]) == 2
    assert "shear-q" in capsys.readouterr().err
