"""What ``stewart-apc run`` shows: where there is no terminal (a pipe, CI's log) a header
and a whole row every second, never cut to 80 columns, and the summary once, its lines
whole, with stdout and stderr together; with ``--view`` the meshcat view of the run while
it runs."""

import json
import subprocess
import sys
import threading

import pytest
import tomli_w

from tests.helpers import patient, rig_data

pytestmark = [pytest.mark.realtime, pytest.mark.timeout(300)]

HEADINGS = ("t (s)", "preload (N)", "command (N)", "min leg (N)", "late (us)", "status")


def test_a_run_without_a_terminal_prints_whole_rows_and_its_summary_once(tmp_path):
    (tmp_path / "rig.toml").write_text(tomli_w.dumps(patient(rig_data())))
    argv = ["run", "--config", str(tmp_path / "rig.toml"), "--duration", "2.5"]
    done = subprocess.run(
        [sys.executable, "-m", "stewart_apc", *argv, "--log", str(tmp_path / "run.csv")],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        stdin=subprocess.DEVNULL,
        text=True,
        timeout=240,
        env={"PATH": "/usr/bin:/bin", "COLUMNS": "80", "TERM": "dumb"},
    )
    out = done.stdout
    assert done.returncode == 0, out
    lines = out.splitlines()
    assert "…" not in out and "..." not in out
    headers = [line for line in lines if all(h in line for h in HEADINGS)]
    assert len(headers) == 1
    rows = lines[lines.index(headers[0]) + 1 : lines.index(headers[0]) + 4]
    # the first tick's row (that tick may start late), then one at each whole second; each
    # of the ten columns there
    times = [float(row.split()[0]) for row in rows]
    assert 0.0 <= times[0] < 0.5 and times[1:] == pytest.approx([1.0, 2.0], abs=0.02), times
    assert all(len(row.split()) == 10 and len(row) > 80 for row in rows)
    # the summary, once, each line whole (none wrapped at 80 columns)
    assert sum(line.startswith("outcome: ") for line in lines) == 1
    assert sum(" ticks at 100 Hz" in line for line in lines) == 1
    (legs,) = [line for line in lines if line.startswith("legs: lowest")]
    assert legs.endswith("oscillation detections")
    (link,) = [line for line in lines if line.startswith("link: telemetry ")]
    assert link.endswith("forged 0, malformed 0, nonfinite 0")
    (final,) = [line for line in lines if line.startswith("final state: ")]
    assert final.endswith("run.csv")
    assert "┃" not in out and "│" not in out  # no table drawn at the end


def watch(url: str, counts: dict[str, int]) -> threading.Thread:
    """A meshcat client on the viewer's websocket: counts each command it is sent by kind
    and path, until the server goes away."""
    import asyncio

    import umsgpack
    from tornado.websocket import websocket_connect

    async def listen() -> None:
        socket = await websocket_connect(url.replace("http://", "ws://").split("/static")[0])
        while (message := await socket.read_message()) is not None:
            data = umsgpack.unpackb(message)
            key = f"{data.get('type')} {data.get('path')}"
            counts[key] = counts.get(key, 0) + 1

    thread = threading.Thread(target=lambda: asyncio.run(listen()), daemon=True)
    thread.start()
    return thread


def test_run_view_shows_the_run_while_it_runs_and_the_run_completes(tmp_path):
    """``run --view``: a meshcat client on the view's page is sent frame after frame of the
    platform during the run; the run itself completes, and its ``--mcap`` is written."""
    (tmp_path / "rig.toml").write_text(tomli_w.dumps(patient(rig_data())))
    argv = ["run", "--config", str(tmp_path / "rig.toml"), "--duration", "4", "--view"]
    argv += ["--json", "--log", str(tmp_path / "run.csv"), "--mcap", str(tmp_path / "run.mcap")]
    process = subprocess.Popen(
        [sys.executable, "-m", "stewart_apc", *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        stdin=subprocess.DEVNULL,
        text=True,
    )
    counts: dict[str, int] = {}
    try:
        first = process.stderr.readline()
        assert "live view at http://127.0.0.1:" in first, first
        listener = watch(first.split(" at ", 1)[1].strip(), counts)
        out, err = process.communicate(timeout=240)
    finally:
        process.kill()
    assert process.returncode == 0, err
    summary = json.loads(out)
    assert summary["outcome"] == "completed", summary
    listener.join(timeout=10)
    moved = counts.get("set_transform /meshcat/stewart/bodies/platform_0", 0)
    coloured = counts.get("set_property /meshcat/stewart/bodies/leg1_cylinder_0/safe", 0)
    # The scene once when the client connected, then frames while the run ran: about 30 a
    # second on a quiet machine, a few a second beside a loaded suite (the feeder is an
    # ordinary process and drops stale rows rather than slowing the loop; the rate is
    # bench_runtime.py's to measure, not this test's).
    assert moved >= 3 and coloured >= 3, counts
    assert summary["mcap"] == str(tmp_path / "run.mcap") and (tmp_path / "run.mcap").stat().st_size
