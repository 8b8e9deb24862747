"""The designer on dask.distributed: a LocalCluster of two processes evaluates the same
candidates as the serial run and returns the same result for a fixed seed; the command
line runs it and reports bad input as one line. The local cluster speaks mutual TLS and
turns away peers without its certificate; a tls:// scheduler given by address is reached
with certificate files, and refuses a client with others."""

import asyncio
import json
import logging
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from distributed import LocalCluster
from distributed.comm import connect
from distributed.security import Security
from distributed.utils import silence_logging_cmgr

from stewart_apc.cli import main
from stewart_apc.design.evaluation import DesignProblem
from stewart_apc.design.loads import read_loads
from stewart_apc.design.pareto_search import SearchSettings, search
from stewart_apc.design.scale_out import DaskMap, dask_client
from stewart_apc.design.scheduler_link import connect_scheduler, scheduler_security
from stewart_apc.design.workspace import read_workspace
from stewart_apc.errors import InputError

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
DESIGNS = ROOT / "designs"
SMALL = SearchSettings(seed=7, maxiter=4, popsize=4, weights=(0.0, 0.5), polish=40)
DESIGN = ["design", "--workspace", "paper-workspace", "--loads", "paper-loads"]


def test_serial_and_dask_runs_give_identical_results(inner):
    workspace = read_workspace(DESIGNS / "paper-workspace.toml", inner)
    problem = DesignProblem(inner, workspace, read_loads(DESIGNS / "paper-loads.toml"), 1)
    serial = search(problem, SMALL)
    with dask_client(workers=2) as client:
        spread = DaskMap(client)
        assert spread.workers == 2
        distributed = search(problem, SMALL, spread)
    assert distributed.best == serial.best
    assert distributed.front == serial.front
    assert distributed.evaluations == serial.evaluations
    np.testing.assert_array_equal(distributed.cloud, serial.cloud)


def cli(*argv):
    return subprocess.run(
        [sys.executable, "-m", "stewart_apc", "design", *argv],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=ROOT,
    )


def test_design_command_writes_the_front_the_design_and_the_view(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    code = main([
        "design",
        "--platform", "paper-inner",
        "--workspace", "designs/paper-workspace.toml",
        "--loads", "designs/paper-loads.toml",
        "--maxiter", "3", "--popsize", "3", "--workers", "0",
        "--rank", "paper-inner,paper-upper",
        "--out", str(tmp_path), "--json",
    ])  # fmt: skip
    assert code == 0, capsys.readouterr().err
    report = json.loads(capsys.readouterr().out)
    (design,) = report["designs"]
    assert design["m"] == 1 and design["exact_check"]["poses"] == 13
    ranked = {r["platform"]: r["measure"] for r in report["ranked"]}
    assert ranked["paper-inner"] > 0 > ranked["paper-upper"]
    assert (tmp_path / "front.png").stat().st_size > 10_000
    from stewart_apc.model.platform_files import load_platform

    chosen = load_platform(tmp_path / "design-m1.toml")
    assert np.allclose(chosen.redundant_base_joints[0] * 1e3, design["best"]["base_joints_mm"][0])
    assert "meshcat" in (tmp_path / "view-m1.html").read_text()


BAD_BASE = ["--workspace", "designs/paper-workspace.toml", "--loads", "designs/paper-loads.toml"]


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["--legs", "4"], "--legs = '4'"),
        (["--legs", "3..1"], "must not run backwards"),
        (["--workspace", "designs/missing.toml"], "--workspace = 'designs/missing.toml'"),
        (["--weights", "a,b"], "--weights"),
    ],
)
def test_bad_design_input_is_one_line_naming_it(argv, expected, capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert main(["design", *BAD_BASE, *argv, "--workers", "0"]) == 2
    err = capsys.readouterr().err
    assert expected in err and len(err.splitlines()) == 1, err


def test_a_scheduler_that_is_no_address_is_one_line_from_the_process():
    # In a process of its own: distributed logs to the stderr it was set up with, which
    # a capture in this process would not see.
    done = cli(*BAD_BASE, "--scheduler", "localhost:1", "--workers", "0")
    assert done.returncode == 2
    assert "expected tcp://host:port" in done.stderr and len(done.stderr.splitlines()) == 1


def answers(address: str, security: Security | None = None) -> bool:
    """Whether the server at ``address`` answers distributed's ``identity`` to a peer with
    ``security`` (None: plain TCP to the same port)."""

    async def identity():
        target = address if security is not None else address.replace("tls://", "tcp://")
        args = security.get_connection_args("client") if security is not None else {}
        comm = await connect(target, timeout=3, **args)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    try:
        with silence_logging_cmgr(logging.CRITICAL + 1):
            reply = asyncio.run(asyncio.wait_for(identity(), 10))
    except (OSError, TimeoutError):
        return False
    return isinstance(reply, dict) and "type" in reply


def test_the_local_cluster_refuses_a_peer_without_its_certificate():
    """Plain TCP, and TLS that trusts the cluster's certificate but shows another one, get
    no answer from the scheduler, the worker or its nanny; the run's own client does."""
    stranger = Security.temporary()
    with dask_client(workers=1) as client:
        other = Security(
            tls_ca_file=client.security.tls_ca_file,
            tls_client_cert=stranger.tls_client_cert,
            tls_client_key=stranger.tls_client_key,
            require_encryption=True,
        )
        info = client.scheduler_info()
        ((worker, state),) = info["workers"].items()
        addresses = [info["address"], worker, state["nanny"]]
        assert all(a.startswith("tls://127.0.0.1:") for a in addresses)
        assert [answers(a) for a in addresses] == [False] * 3
        assert [answers(a, other) for a in addresses] == [False] * 3
        assert [answers(a, client.security) for a in addresses] == [True] * 3


@pytest.fixture(scope="module")
def tls_cluster(tmp_path_factory):
    """A cluster over mutual TLS in this process, its CA, certificate and key in files."""
    security = Security.temporary()
    folder = tmp_path_factory.mktemp("tls")
    files = {}
    for name, pem in [
        ("ca.pem", security.tls_ca_file),
        ("cert.pem", security.tls_client_cert),
        ("key.pem", security.tls_client_key),
    ]:
        (folder / name).write_text(pem)
        files[name] = str(folder / name)
    with LocalCluster(
        n_workers=1,
        processes=False,
        dashboard_address=None,
        security=security,
        silence_logs=logging.ERROR,
    ) as cluster:
        yield cluster.scheduler_address, files


def test_a_tls_scheduler_is_reached_with_the_certificate_files(tls_cluster, capsys):
    address, files = tls_cluster
    tls = ["--tls-ca-file", files["ca.pem"], "--tls-cert", files["cert.pem"]]
    tls += ["--tls-key", files["key.pem"]]
    small = ["--maxiter", "1", "--popsize", "2", "--weights", "0", "--json"]
    assert main([*DESIGN, "--scheduler", address, *tls, *small]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["scored_on"] == address and report["designs"][0]["evaluations"] > 0


def test_a_tls_scheduler_without_the_right_certificate_is_one_line(tls_cluster, tmp_path):
    address, files = tls_cluster
    with pytest.raises(InputError, match="tls:// needs --tls-ca-file and --tls-cert"):
        scheduler_security(address)
    stranger = Security.temporary()
    (tmp_path / "other.pem").write_text(stranger.tls_client_cert + stranger.tls_client_key)
    security = scheduler_security(address, files["ca.pem"], str(tmp_path / "other.pem"))
    with pytest.raises(InputError) as error:
        connect_scheduler(address, security, timeout=5.0)
    assert error.value.field == "--scheduler" and "\n" not in str(error.value)
    with pytest.raises(InputError, match="needs a tls:// --scheduler"):
        scheduler_security(address.replace("tls://", "tcp://"), files["ca.pem"])
    with pytest.raises(InputError, match="--tls-ca-file = 'missing.pem': no such file"):
        scheduler_security(address, "missing.pem", files["cert.pem"])
