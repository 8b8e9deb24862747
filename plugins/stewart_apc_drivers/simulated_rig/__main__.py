"""The simulated rig's process: the spec as JSON on the first line of stdin, then one
command a line (:func:`stewart_apc_drivers.simulated_rig.commands.serve`)."""

import json
import sys

from stewart_apc_drivers.simulated_rig.commands import serve

serve(json.loads(sys.stdin.readline()), sys.stdin, sys.stdout)
