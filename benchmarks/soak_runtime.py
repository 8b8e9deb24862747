"""Soak of the runtime against the simulated rig beside two busy CPU processes.

Runs the hold case and every load case of Section 5 at the paper's speed and at 10x, for
``--minutes`` (default 10) at 100 Hz and ``--fast-minutes`` (default 2) at 1 kHz, with two
spinning interpreters beside it (started and stopped here). Reports per run: ticks,
overruns, p99 and max lateness, ticks below f_bt, sign changes of the redundant preload,
oscillation detections, the lowest leg force. The whole default soak takes about
13 x 12 minutes; ``--cases hold,shear-x`` and smaller ``--minutes`` cut it down.

    python benchmarks/soak_runtime.py --json
    python benchmarks/soak_runtime.py --minutes 1 --fast-minutes 0.5 --cases hold,shear-x
"""

from __future__ import annotations

import argparse
import json
import sys
import tomllib
from pathlib import Path

from stewart_apc_drivers.simulated_rig.soak import busy_neighbours, soak

from stewart_apc.model.trajectories import EXPERIMENT_CASES

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--config", default=str(ROOT / "rigs" / "sim.toml"))
    parser.add_argument("--minutes", type=float, default=10.0, help="each run at 100 Hz")
    parser.add_argument("--fast-minutes", type=float, default=2.0, help="each run at 1 kHz")
    parser.add_argument("--cases", default="hold," + ",".join(EXPERIMENT_CASES))
    parser.add_argument("--busy", type=int, default=2, help="busy processes beside it")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    data = tomllib.loads(Path(args.config).read_text())
    plan = []
    for case in args.cases.split(","):
        for speed in (1.0,) if case == "hold" else (1.0, 10.0):
            plan.append((case, speed, 100.0, args.minutes * 60))
            if args.fast_minutes > 0:
                plan.append((case, speed, 1000.0, args.fast_minutes * 60))
    rows = []
    with busy_neighbours(args.busy):
        for i, (case, speed, rate, duration) in enumerate(plan, 1):
            print(f"[{i}/{len(plan)}] {case} x{speed:g} at {rate:g} Hz, {duration:g} s",
                  file=sys.stderr, flush=True)  # fmt: skip
            rows.append(soak(data, case, speed, rate, duration))
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        keys = ["case", "speed", "rate_hz", "ticks", "overruns", "late_us_p99", "late_us_max",
                "ticks_below_threshold", "preload_sign_changes", "oscillation_detections",
                "min_leg_force_N", "outcome"]  # fmt: skip
        print(" | ".join(keys))
        for row in rows:
            print(" | ".join(str(row[k]) for k in keys))
    clean = all(r["ticks_below_threshold"] == 0 and r["preload_sign_changes"] == 0 for r in rows)
    return 0 if clean else 1


if __name__ == "__main__":
    sys.exit(main())
