"""The distribution as a user gets it: built once (``python -m build``: the sdist, and the
wheel from the sdist), installed into a fresh venv within ``constraints.txt``, and used
from a folder outside the checkout, first without any extra and then with the extras the
rig and the screenshot need.

Where the suite's venv has uv (``make`` installs it), uv builds the isolated build
environments and installs the wheel, from the packages ``make`` already fetched, into a
venv made without pip; the wheel and its metadata are the ones pip would install.

One session fixture plays the user's session and keeps what each command printed; each
test judges one command. The installed commands must print what the checkout prints, the
README's Python example must run as written, and a command that needs a missing extra
must say which, in one line. The commands that compute run in one interpreter of the
venv (importing SciPy, Pinocchio and numba once); the script, the exits for a missing
extra and the rig run as processes of their own.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import shutil
import subprocess
import sys
import tarfile
import tomllib
import zipfile
from dataclasses import dataclass
from pathlib import Path

import pytest
import tomli_w

from stewart_apc.cli import main
from tests.helpers import patient

# One worker builds and installs once: the tests share the session fixture.
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("install"), pytest.mark.timeout(1800)]

ROOT = Path(__file__).resolve().parents[1]
PROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
DATA = {"urdf": "stewart_apc/data/urdf", "rigs": "stewart_apc/data/rigs"}
DATA["designs"] = "stewart_apc/data/designs"
# The commands of the user's session, without any extra, then with rig and screenshot.
# The computing ones run in one interpreter of the venv, through the installed CLI's
# ``main`` (what the ``stewart-apc`` script calls): each in a process of its own imported
# SciPy, Pinocchio and numba again. The ones whose property is the script itself or a
# process's exit and stderr run as the command.
IN_ONE = {
    "efficiency": ["efficiency", "--platform", "paper-upper", "--table", "--json"],
    "solve": ["solve", "--platform", "paper-inner", "--wrench", "200,0,0,0,0,0", "--json"],
    "simulate": ["simulate", "experiment", "--duration-scale", "0.005", "--json"],
    "view html": ["view", "--preload", "300", "--html", "view.html"],
}
BASE = {
    "version": ["--version"],
    "run without rig": ["run", "--check"],
    "screenshot without extra": ["view", "--screenshot", "early.png"],
}
WITH_EXTRAS = {
    "check": ["run", "--check", "--log", "check.csv"],
    # The packaged rig as `rig new` writes it, with patient sensors (tests/helpers.py):
    # the suite's other lanes share the machine.
    "run": ["run", "--config", "patient.toml", "--duration", "1", "--json", "--log", "run.csv"],
    "screenshot": ["view", "--preload", "300", "--screenshot", "view.png"],
}
# Commands whose output the checkout's own install must print too.
SAME_AS_CHECKOUT = ("efficiency", "solve")


@dataclass(frozen=True)
class Done:
    code: int
    out: str
    err: str


@dataclass(frozen=True)
class Session:
    dist: dict[str, Path]
    venv: Path
    away: Path
    done: dict[str, Done]
    module_file: str


def run(argv: list[str], cwd: Path, env: dict[str, str]) -> Done:
    done = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
    return Done(done.returncode, done.stdout, done.stderr)


def in_process(argv: list[str]) -> Done:
    """The checkout's own CLI (the suite's editable install) run in this process."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return Done(code, out.getvalue(), err.getvalue())


# Run by the venv's interpreter: where it imported the package from, and what each
# command of its argument (JSON) exited with and printed, run as ``in_process`` runs it.
IN_ONE_SCRIPT = """
import contextlib, io, json, sys
import stewart_apc
from stewart_apc.cli import main

done = {}
for name, argv in json.loads(sys.argv[1]).items():
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    done[name] = [code, out.getvalue(), err.getvalue()]
print(json.dumps([stewart_apc.__file__, done]))
"""


def source_copy(folder: Path) -> Path:
    """The checkout's files (tracked, and new ones not ignored) copied to ``folder``: a
    build in the checkout itself rewrites its ``stewart_apc.egg-info``, which the suite's
    other workers read entry points from while it is half written."""
    listed = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=ROOT, capture_output=True, check=True,
    ).stdout.decode().split("\0")  # fmt: skip
    for name in filter(None, listed):
        if (ROOT / name).is_file():
            (folder / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, folder / name)
    return folder


def readme_example() -> str:
    """The first Python block under the README's "In Python"."""
    text = (ROOT / "README.md").read_text()
    section = text.split("\n## In Python\n", 1)[1]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


@pytest.fixture(scope="session")
def session(tmp_path_factory) -> Session:
    out = tmp_path_factory.mktemp("dist")
    uv = Path(sys.executable).parent / "uv"
    installer = ["--installer", "uv"] if uv.exists() else []
    source = source_copy(tmp_path_factory.mktemp("source"))
    built = run(
        [sys.executable, "-m", "build", *installer, "--outdir", str(out), str(source)],
        source,
        {**os.environ, "PATH": f"{uv.parent}{os.pathsep}{os.environ['PATH']}"},
    )
    assert built.code == 0, built.out[-4000:] + built.err[-4000:]
    (wheel,) = out.glob("*.whl")
    (sdist,) = out.glob("*.tar.gz")
    venv = tmp_path_factory.mktemp("venv")
    without_pip = ["--without-pip"] if uv.exists() else []
    subprocess.run([sys.executable, "-m", "venv", *without_pip, str(venv)], check=True, timeout=300)
    away = tmp_path_factory.mktemp("away")
    # A user's venv holds bytecode (pip compiles at install); uv installs none, so the
    # session's interpreters write it, where PYTHONDONTWRITEBYTECODE would have each of
    # them compile SciPy's and numba's sources again.
    unset = ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONDONTWRITEBYTECODE")
    env = {k: v for k, v in os.environ.items() if k not in unset}
    env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env['PATH']}"
    python = str(venv / "bin" / "python")
    if uv.exists():
        pip = [str(uv), "pip", "install", "--quiet", "--python", python]
    else:
        pip = [python, "-m", "pip", "install", "--quiet"]
    pip += ["-c", str(ROOT / "constraints.txt")]
    installed = run([*pip, str(wheel)], away, env)
    assert installed.code == 0, installed.err[-4000:]
    command = str(venv / "bin" / "stewart-apc")
    done = {name: run([command, *argv], away, env) for name, argv in BASE.items()}
    together = run([python, "-c", IN_ONE_SCRIPT, json.dumps(IN_ONE)], away, env)
    assert together.code == 0, together.err[-4000:]
    where, ran = json.loads(together.out)
    done |= {name: Done(*outcome) for name, outcome in ran.items()}
    (away / "example.py").write_text(readme_example())
    done["readme"] = run([python, "example.py"], away, env)
    extras = run([*pip, f"{wheel}[rig,screenshot]"], away, env)
    assert extras.code == 0, extras.err[-4000:]
    written = run([command, "rig", "new", "--simulated", "-o", "template.toml"], away, env)
    assert written.code == 0, written.err
    template = tomllib.loads((away / "template.toml").read_text())
    (away / "patient.toml").write_text(tomli_w.dumps(patient(template)))
    done |= {name: run([command, *argv], away, env) for name, argv in WITH_EXTRAS.items()}
    for name in SAME_AS_CHECKOUT:
        done[f"{name} in the checkout"] = in_process(IN_ONE[name])
    return Session({"wheel": wheel, "sdist": sdist}, venv, away, done, where)


def ok(session: Session, name: str) -> Done:
    done = session.done[name]
    assert done.code == 0, f"{name}: exit {done.code}\n{done.err[-4000:]}"
    return done


def test_the_package_runs_from_the_venv_not_the_checkout(session):
    assert session.module_file.startswith(str(session.venv))
    assert "site-packages/stewart_apc/" in session.module_file
    assert ok(session, "version").out.strip() == f"stewart-apc {PROJECT['version']}"


def test_the_wheel_carries_every_data_file_of_the_repository(session):
    with zipfile.ZipFile(session.dist["wheel"]) as wheel:
        names = set(wheel.namelist())
        for folder, packaged in DATA.items():
            files = [
                p
                for p in (ROOT / folder).rglob("*")
                if p.is_file() and "__pycache__" not in p.parts
            ]
            assert files
            for path in files:
                inside = f"{packaged}/{path.relative_to(ROOT / folder).as_posix()}"
                assert wheel.read(inside) == path.read_bytes(), inside
        shipped = {n for n in names if n.startswith("stewart_apc/data/")}
        assert len(shipped) == 1 + sum(
            len([p for p in (ROOT / f).rglob("*") if p.is_file() and "__pycache__" not in p.parts])
            for f in DATA
        )


def test_the_wheel_carries_every_module_and_the_licence(session):
    with zipfile.ZipFile(session.dist["wheel"]) as wheel:
        names = set(wheel.namelist())
        metadata = wheel.read(next(n for n in names if n.endswith(".dist-info/METADATA"))).decode()
    for root in ("src", "plugins"):
        for path in (ROOT / root).rglob("*.py"):
            assert path.relative_to(ROOT / root).as_posix() in names
    assert "stewart_apc/py.typed" in names
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
    assert "License-Expression: BSD-3-Clause" in metadata.splitlines()
    assert 'Requires-Dist: pyserial>=3.5; extra == "rig"' in metadata.splitlines()
    assert not [
        line
        for line in metadata.splitlines()
        if line.startswith("Requires-Dist: pyserial") and "extra" not in line
    ]


def test_the_sdist_holds_the_data_folders_and_builds_the_wheel(session):
    with tarfile.open(session.dist["sdist"]) as sdist:
        top = f"stewart_apc-{PROJECT['version']}"
        names = set(sdist.getnames())
    for name in (
        "setup.py",
        "LICENSE",
        "urdf/paper-upper.toml",
        "urdf/calibration/paper-upper.toml",
        "rigs/sim.toml",
        "designs/paper-loads.toml",
    ):
        assert f"{top}/{name}" in names, name


def untimed(text: str) -> dict:
    """A command's JSON without its timings (``solve_us``, ``solve_us_cold``): the first
    solve in a fresh venv compiles its kernels."""
    return {k: v for k, v in json.loads(text).items() if "_us" not in k}


def test_efficiency_and_solve_print_what_the_checkout_prints(session):
    for name in SAME_AS_CHECKOUT:
        installed, checkout = ok(session, name), ok(session, f"{name} in the checkout")
        assert untimed(installed.out) == untimed(checkout.out)
    table = {row["axis"]: row for row in json.loads(ok(session, "efficiency").out)["rows"]}
    assert table["tx"]["usable"] == [-65.0, 65.0]  # Table 3, upper platform
    solved = json.loads(ok(session, "solve").out)
    assert solved["status"] in ("optimal", "safe") and len(solved["leg_forces"]) == 6


def test_the_experiment_simulation_runs(session):
    result = json.loads(ok(session, "simulate").out)
    runs = result if isinstance(result, list) else [result]
    assert all(len(r["rms_um"]) == 3 and r["max_load"] > 0 for r in runs)


def test_the_readme_example_runs_as_written(session):
    status = ok(session, "readme").out.split()[0]
    assert status.lower().removeprefix("status.") in ("optimal", "safe")


def test_the_view_writes_its_page_without_any_extra(session):
    ok(session, "view html")
    page = (session.away / "view.html").read_text()
    assert "<html" in page.lower() and len(page) > 10_000


def test_a_command_that_needs_an_extra_names_it_in_one_line(session):
    for name, extra in (("run without rig", "rig"), ("screenshot without extra", "screenshot")):
        done = session.done[name]
        assert done.code == 2, done.err
        assert done.err.strip().endswith(f"pip install 'stewart-apc[{extra}]'"), done.err
        assert len(done.err.strip().splitlines()) == 1, done.err


def test_the_packaged_rig_runs_with_the_rig_extra(session):
    assert "preflight passed" in ok(session, "check").out
    assert not (session.away / "check.csv").exists()
    summary = json.loads(ok(session, "run").out)
    assert summary["outcome"] == "completed"
    assert summary["ticks"] > 0
    assert (session.away / "run.csv").is_file()


def test_the_screenshot_shows_the_platform(session):
    from matplotlib.image import imread

    ok(session, "screenshot")
    image = imread(session.away / "view.png")
    assert image.shape[0] > 100 and image.shape[1] > 100
    assert image[..., :3].std() > 0.02  # not a blank canvas
