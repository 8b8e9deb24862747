"""The simulated rig's process: the spec as JSON on the first line of stdin, then one
command a line (:func:`stewart_apc_drivers.simulated_rig.commands.serve`).

Its devices stand for hardware with processors of their own, but their threads share one
interpreter lock, which a busy thread keeps for the switch interval before it must hand
it over. At Python's default 5 ms a controller cycle could hold up the EPOS2's answer (and
so the command it carries) by as much: six tunes of the 12 ms drive beside the slow test
lane found its lag at 12.4-13.9 ms (mean 12.8 ms; the command latency's standard deviation
2.4 ms on average); at the runtime's 0.5 ms, six found it at 11.8-12.8 ms (mean 12.3 ms;
1.9 ms)."""

import json
import sys

from stewart_apc.runtime import SWITCH_INTERVAL
from stewart_apc_drivers.simulated_rig.commands import serve

sys.setswitchinterval(SWITCH_INTERVAL)
serve(json.loads(sys.stdin.readline()), sys.stdin, sys.stdout)
