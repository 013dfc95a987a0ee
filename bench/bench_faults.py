"""Fault-campaign benchmark (run on demand): `python bench/bench_faults.py [--seconds S] [--seeds N]`.

Prints the campaign's wall time over the first S seconds of Manhattan in one process and in a pool of one
process per core, from this one run, and their ratio (the pool's speed-up).
"""

from __future__ import annotations

import argparse
import os
import time

from hil.faults.campaign import campaign, matrix
from plant.cycle import load_shipped


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=60.0, help="the first S s of the cycle (default 60)")
    ap.add_argument("--seeds", type=int, default=1)
    args = ap.parse_args()
    cycle = load_shipped("manhattan").truncated(args.seconds)
    scenarios = matrix(cycle, args.seeds)
    walls = {}
    for workers in (1, os.cpu_count() or 1):
        t0 = time.perf_counter()
        campaign(cycle, scenarios, workers)
        walls[workers] = time.perf_counter() - t0
    runs = len(scenarios) + 1  # and the fault-free run
    for workers, wall in walls.items():
        print(f"{runs} runs of {args.seconds:.0f} s, {workers} process(es): {wall:.1f} s ({wall / runs:.2f} s a run)")
    one, many = walls[1], walls[max(walls)]
    print(f"pool speed-up: {one / many:.2f} x on {max(walls)} cores")


if __name__ == "__main__":
    main()
