"""Every subcommand with every choice it offers, at small sizes, answers with exit code 0 and
sane output; --help and strategies start without the heavy libraries.

The choices are read from the parser itself (every option with ``choices``, the platform
presets, the installed strategies), so that a choice added later is covered without a
change here. Most runs are in process, one interpreter for all; every subcommand run here
also runs once as a real process, and every command's --help in one fresh interpreter.
"""

import argparse
import json
import math
import subprocess
import sys

import pytest

from stewart_apc.cli import build_parser, demo, main
from stewart_apc.cli import common as cli_common
from stewart_apc.cli.strategies import GROUP, installed_strategies, literal_summary
from stewart_apc.model.platform_files import load_platform
from stewart_apc.model.presets import available_presets
from stewart_apc.model.trajectories import EXPERIMENT_CASES, OPTIMISATION_CASES
from stewart_apc.preload.registry import available_strategies

pytestmark = pytest.mark.slow

# Small sizes: a 2 Hz optimisation (61 ticks), a 1/200 experiment and threshold, one load
# case to compare.
BASE = {
    "efficiency": ["efficiency", "--from", "-10", "--to", "10", "--step", "10"],
    "solve": ["solve", "--wrench", "200,0,0,0,0,0"],
    "compare": ["compare", "--strategies", "interval", "--cases", "shear-x"],
    "models": ["models", "--frequencies", "5"],
    "simulate optimisation": ["simulate", "optimisation", "--rate", "2"],
    "simulate force-control": ["simulate", "force-control"],
    "simulate experiment": ["simulate", "experiment", "--duration-scale", "0.005"],
    "simulate threshold": [
        "simulate",
        "threshold",
        "--case",
        "shear-x",
        "--duration-scale",
        "0.005",
    ],
    "strategies": ["strategies"],
}
# Commands without a size of their own: their Section 4.2 cases run ten times faster here,
# each with its three cycles (301 ticks, not 3001); they run at full size as processes.
FASTER_CASES = {"compare", "simulate force-control"}
# Commands whose runs belong to other tests: the runtime and the simulated rig
# (test_runtime.py, test_safe_exit.py, test_tune_rig.py), rig templates
# (test_rig_template.py), the viewer (test_view*.py, a screenshot takes seconds), platform
# files (test_platform_cli.py), the demo (once, below), the designer
# (test_design_dask.py: a search and a cluster take seconds).
ELSEWHERE = {
    "run",
    "tune",
    "rig new",
    "rig keys",
    "simulate rig",
    "view",
    "plot",
    "export",
    "platform new",
    "platform check",
    "platform keys",
    "demo",
    "design",
}
HEAVY = (
    "pinocchio",
    "scipy",
    "numba",
    "matplotlib",
    "stewart_apc.model.compiled_geometry",
    # the package and its registry are light: the parsers offer the installed models
    "stewart_apc.dynamics.affine",
    "stewart_apc.dynamics.model",
    "stewart_apc.dynamics.paper",
    "stewart_apc.dynamics.rigid",
    "stewart_apc.dynamics.static",
    # the package itself is a docstring; listing reads its modules' source, imports none
    "stewart_apc_strategies.interval",
    "stewart_apc_strategies.incremental",
    "stewart_apc_strategies.qp",
    "stewart_apc_strategies.lp",
    "qpsolvers",
    "highspy",
    "meshcat",
    "stewart_apc.runtime",
    "stewart_apc_drivers",
)


def leaf_parsers(parser: argparse.ArgumentParser, words=()) -> dict[str, argparse.ArgumentParser]:
    """``{"simulate optimisation": parser, ...}``: every parser that runs a command."""
    found = {}
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                found.update(leaf_parsers(sub, (*words, name)))
    if not found and words:
        found[" ".join(words)] = parser
    return found


COMMANDS = leaf_parsers(build_parser())


def choices(command: str) -> list[tuple[str, str]]:
    """``(option, value)`` for every choice ``command`` offers."""
    out = []
    for action in COMMANDS[command]._actions:
        option = next((o for o in action.option_strings if o.startswith("--")), None)
        if option is None or option == "--help":
            continue
        if action.choices:
            out += [(option, str(c)) for c in action.choices]
        elif option == "--platform":
            out += [(option, p) for p in available_presets()]
        elif option in ("--strategy", "--strategies"):
            out += [(option, s) for s in available_strategies()]
    return out


RUNS = [(command, option, value) for command in BASE for option, value in choices(command)]
# A preset with several redundant legs: the default interval strategy handles one, so its
# runs use qp, and the force-tracking and experiment simulations refuse it by design.
SEVERAL_LEGS = {
    "solve": ["--strategy", "qp"],
    "compare": ["--strategies", "qp"],
    "simulate optimisation": ["--strategy", "qp"],
}
ONE_LEG_ONLY = {"simulate force-control", "simulate experiment", "simulate threshold"}


@pytest.fixture
def sized(monkeypatch):
    """``sized(command)``: the load cases at the size this module runs ``command`` at."""

    def size(command: str) -> None:
        if command in FASTER_CASES:
            for name, case in OPTIMISATION_CASES.items():
                monkeypatch.setitem(OPTIMISATION_CASES, name, case.scaled(0.1))

    return size


def finite_json(text: str):
    """The JSON, refusing NaN and infinities (which json.loads would take)."""

    def refuse(constant):
        raise AssertionError(f"{constant} in the output")

    return json.loads(text, parse_constant=refuse)


def numbers(data):
    if isinstance(data, dict):
        for v in data.values():
            yield from numbers(v)
    elif isinstance(data, list):
        for v in data:
            yield from numbers(v)
    elif isinstance(data, int | float) and not isinstance(data, bool):
        yield data


def check_sane(command: str, data, m: int = 1) -> None:
    assert all(math.isfinite(v) for v in numbers(data))
    if command == "efficiency":
        # Table 3's usable range is the one redundant leg's: with several, leg 7's alone
        assert (m > 1 or data["usable"] is not None) and len(data["points"]) == 3
    elif command == "solve":
        assert data["status"] in ("optimal", "safe", "danger", "infeasible")
        assert len(data["leg_forces"]) == 6 and len(data["a"]) == 6
    elif command == "compare":
        (row,) = data["rows"]
        assert row["case"] == "shear-x" and row["total_cost_Ns"] > 0
    elif command == "models":
        assert len(data["rows"]) == 6
    elif command == "simulate optimisation":
        assert data["ticks"] == 61 and data["max_leg_force"] > 0
    elif command == "simulate force-control":
        assert data["max_error_N"] >= 0
    elif command == "simulate experiment":
        runs = data if isinstance(data, list) else [data]
        assert all(len(r["rms_um"]) == 3 and r["max_load"] > 0 for r in runs)
    elif command == "simulate threshold":
        assert "shear-x" in data["cases"]
        worst = max(c["excursion_N"] for c in data["cases"].values())
        assert data["f_bt_N"] == pytest.approx(worst, abs=0.05)
    elif command == "strategies":
        assert {"interval", "incremental", "qp", "lp"} <= {s["name"] for s in data}


def test_every_command_is_run_here_or_named_elsewhere():
    assert set(COMMANDS) == set(BASE) | ELSEWHERE


def test_each_command_offers_choices_that_are_run():
    offered = {command for command, _, _ in RUNS}
    assert offered == set(BASE) - {"strategies"}
    assert ("simulate experiment", "--preload", "both") in RUNS
    assert ("efficiency", "--axis", "rz") in RUNS


@pytest.mark.parametrize(("command", "option", "value"), RUNS, ids=lambda v: str(v))
def test_every_choice_runs(capsys, sized, command, option, value):
    sized(command)
    argv = [*BASE[command], option, value, "--json"]
    m = load_platform(value).n_redundant if option == "--platform" else 1
    if m > 1 and command in ONE_LEG_ONLY:
        assert main(argv) == 2
        assert f"one redundant leg (m = 1); this platform has m = {m}" in capsys.readouterr().err
        return
    if m > 1:
        argv += SEVERAL_LEGS.get(command, [])
    assert main(argv) == 0, capsys.readouterr().err
    check_sane(command, finite_json(capsys.readouterr().out), m)


@pytest.mark.parametrize("command", list(BASE))
def test_every_command_prints_its_table(capsys, sized, command):
    sized(command)
    assert main(BASE[command]) == 0
    out = capsys.readouterr().out
    assert len(out.splitlines()) > 3


def test_efficiency_table_3_on_every_preset(capsys):
    for preset in available_presets():
        assert main(["efficiency", "--platform", preset, "--table", "--json"]) == 0
        rows = finite_json(capsys.readouterr().out)["rows"]
        assert [r["axis"] for r in rows] == ["tx", "ty", "tz", "rx", "ry", "rz"]
        assert all(r["full_range"][0] < 0 < r["full_range"][1] for r in rows)


def test_experiment_table_7(capsys):
    assert main(["simulate", "experiment", "--table", "--duration-scale", "0.005", "--json"]) == 0
    table = finite_json(capsys.readouterr().out)
    rows = table["rows"]
    assert len(rows) == 12 and {r["preload"] for r in rows} == {"dmp", "apc"}
    assert "calibrated" in table["settings"] and len(table["ratios"]) == 6


def test_figures_and_series_are_written(tmp_path, capsys):
    runs = [
        ["efficiency", "--axis", "ry", "--from", "-5", "--to", "5", "--step", "5"],
        ["simulate", "optimisation", "--rate", "2", "--out", str(tmp_path / "opt.csv")],
        ["simulate", "force-control"],
        ["simulate", "experiment", "--duration-scale", "0.005", "--out", str(tmp_path / "x.csv")],
    ]
    for k, argv in enumerate(runs):
        figure = tmp_path / f"fig{k}.png"
        assert main([*argv, "--plot", str(figure), "--json"]) == 0
        assert figure.stat().st_size > 10_000
    assert (tmp_path / "opt.csv").stat().st_size > 1000 and (tmp_path / "x.csv").exists()
    capsys.readouterr()


def test_light_names_agree_with_the_modules_that_own_them():
    from stewart_apc.preload.problem import SIGN_PATTERNS
    from stewart_apc.preload.registry import ENTRY_POINT_GROUP, describe_strategies

    assert cli_common.SIGN_PATTERNS == SIGN_PATTERNS
    assert GROUP == ENTRY_POINT_GROUP
    described = [(s.name, s.summary, s.distribution, s.target) for s in describe_strategies()]
    listed = [(s.name, s.summary, s.distribution, s.target) for s in installed_strategies()]
    assert listed == described


def test_a_summary_that_is_no_literal_is_not_guessed(tmp_path, monkeypatch):
    from importlib.metadata import EntryPoint

    (tmp_path / "computed_summary.py").write_text(
        "class Literal:\n    summary = 'stated'\n\n"
        "class Computed:\n    summary = 'sta' + 'ted'\n\n"
        "class Inherited(Literal):\n    pass\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))

    def entry(target):
        return EntryPoint(name="x", value=f"computed_summary:{target}", group=GROUP)

    assert literal_summary(entry("Literal")) == "stated"
    assert literal_summary(entry("Computed")) is None
    assert literal_summary(entry("Inherited")) is None
    assert literal_summary(entry("Missing")) is None
    assert "computed_summary" not in sys.modules


def test_demo_prints_the_tables_and_writes_the_figures(tmp_path, capsys, monkeypatch):
    # Every section of it at the smoke sizes above: Table 7's thirteen runs at the paper's
    # speed are four fifths of the demo's time and say nothing more here (their results
    # are the calibration's tests'). The lowest resolution it offers: the figures are
    # checked for being written.
    fast = {name: case.scaled(0.005) for name, case in EXPERIMENT_CASES.items()}
    monkeypatch.setattr(demo, "EXPERIMENT_CASES", fast)
    assert main(["demo", "--out", str(tmp_path), "--dpi", "50"]) == 0, capsys.readouterr().err
    out = capsys.readouterr().out
    assert "Table 3" in out and "Table 7 predicted" in out
    assert {"fig9.png", "fig10.png", "fig12.png", "fig16.png", "fig16-no-dead-mass.png"} <= {
        p.name for p in tmp_path.iterdir()
    }


# -- real processes ----------------------------------------------------------------------


def cli(*argv: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "stewart_apc", *argv],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


@pytest.mark.parametrize("command", list(BASE))
def test_every_command_as_a_process(command):
    done = cli(*BASE[command], "--json")
    assert done.returncode == 0, done.stderr
    check_sane(command, finite_json(done.stdout))


def test_version():
    from importlib.metadata import version

    done = cli("--version")
    assert done.returncode == 0 and done.stdout.strip() == f"stewart-apc {version('stewart-apc')}"


def test_help_and_strategies_import_nothing_heavy():
    """One fresh interpreter: --help, strategies, and every command's --help, each help
    starting with its command's usage line."""
    helps = [[*c.split(), "--help"] for c in COMMANDS]
    code = f"""
import contextlib, io, json, sys
from stewart_apc.cli import main
heavy = {HEAVY!r}
found, printed = {{}}, {{}}
for argv in [["--help"], ["strategies"], ["strategies", "--json"], *{helps!r}]:
    with contextlib.redirect_stdout(io.StringIO()) as out:
        assert main(argv) == 0, argv
    found[" ".join(argv)] = sorted(
        m for m in sys.modules if any(m == h or m.startswith(h + ".") for h in heavy)
    )
    printed[" ".join(argv)] = out.getvalue()
print(json.dumps([found, printed]))
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    found, printed = json.loads(done.stdout)
    loaded = {argv: mods for argv, mods in found.items() if mods}
    assert loaded == {}
    for command in ["", *COMMANDS]:
        usage = f"usage: stewart-apc {command}".rstrip()
        assert printed[f"{command} --help".lstrip()].startswith(usage), command
