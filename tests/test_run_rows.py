"""``stewart-apc run``'s plain rows where there is no terminal, on ticks made up here: the
first tick's row, then one at each whole second of the run, however late a tick starts
(the realtime lane's test_run_output runs the same rows on the simulated rig)."""

from types import SimpleNamespace

import pytest

import stewart_apc.runtime.loop
from stewart_apc.cli.run import HEADINGS, _run_with_rows
from stewart_apc.runtime import GuardStats
from stewart_apc.runtime.tick_loop import TickView

RATE = 100.0
STATS = GuardStats(85.0, 0, 0, 0, 10.0, 0)


def rows_printed(ticks, monkeypatch, capsys):
    """The times (s) of the rows printed for a run whose ticks start at ``ticks``."""

    def run(rig, duration, log, on_tick, **_):
        for k, t in enumerate(ticks):
            on_tick(TickView(k, t, 1e6 * (t - k / RATE), 10.0, -100.0, -100.0, "safe", STATS))
        return "summary"

    monkeypatch.setattr(stewart_apc.runtime.loop, "run", run)
    rig = SimpleNamespace(rate_hz=RATE)
    assert _run_with_rows(rig, 2.5, None, None, None) == "summary"
    lines = capsys.readouterr().err.splitlines()
    assert all(heading in lines[0] for heading in HEADINGS)
    return [float(line.split()[0]) for line in lines[1:]]


def test_a_row_at_the_first_tick_then_one_at_each_whole_second(monkeypatch, capsys):
    ticks = [k / RATE for k in range(251)]
    assert rows_printed(ticks, monkeypatch, capsys) == [0.0, 1.0, 2.0]


@pytest.mark.parametrize("first_late_s", [0.005, 0.031, 0.3])
def test_a_late_tick_moves_no_row_after_its_own(monkeypatch, capsys, first_late_s):
    # The first tick (the first after the drives enable) starts late, and the deadlines it
    # passed are skipped; the rest start on time, but for the one due at 1 s, 7 ms late.
    ticks = [first_late_s] + [k / RATE for k in range(1, 251) if k / RATE > first_late_s]
    ticks[ticks.index(1.0)] = 1.007
    assert rows_printed(ticks, monkeypatch, capsys) == pytest.approx(
        [round(first_late_s, 2), 1.01, 2.0]
    )
