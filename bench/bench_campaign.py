"""Fault-campaign benchmarks (run on demand, not in CI):
`python bench/bench_campaign.py [--seeds 10] [--workers 2] [--duration S] [--no-dask]`.

Prints, from this one run, over the Manhattan cycle (or its first S seconds):
- one scenario from t = 0 to the cycle's end, as the campaign ran before snapshots (two scenarios timed), and
  the full matrix projected from it on `--workers` processes;
- the full matrix (11 faults x `--seeds`) from snapshots on a local pool of `--workers` processes
  (target: <= 120 s for 10 seeds on this machine);
- the same on a real `dask scheduler` with `--workers` single-threaded `dask worker` processes on 127.0.0.1
  (target: within 1.3x of the local pool);
and the ratios, with the verdicts of both runs compared.
"""

from __future__ import annotations

import argparse
import time

from hil.batch.executor import DaskExecutor, Executor
from hil.batch.local_dask import local_cluster
from hil.faults import campaign
from plant.cycle import load_shipped
from plant.maps import default_map
from plant.params import DEFAULT


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(prog="python bench/bench_campaign.py")
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--duration", type=float, help="the first S seconds of the cycle (default: all of it)")
    parser.add_argument("--no-dask", action="store_true", help="skip the Dask run")
    args = parser.parse_args()
    cycle = load_shipped("manhattan").truncated(args.duration)
    scenarios = campaign.matrix(cycle, args.seeds)
    lm = default_map(DEFAULT)
    whole = []
    for s in scenarios[:2]:
        _, seconds = _timed(lambda s=s: campaign.run_one(cycle, s.fault, s.seed, lm))
        whole.append(seconds)
    per_scenario_s = sum(whole) / len(whole)
    projected_s = per_scenario_s * len(scenarios) / args.workers
    local, local_s = _timed(lambda: campaign.campaign(cycle, scenarios, Executor(args.workers)))
    n = len(scenarios)
    where = f"{cycle.name} ({cycle.duration_s:.0f} s)"
    print(f"fault campaign, {where}, {n} scenarios (11 faults x {args.seeds} seeds), {args.workers} workers")
    print(f"  {'whole cycle per scenario (before snapshots)':52s} {per_scenario_s:8.1f} s")
    print(f"  {'full matrix so, projected':52s} {projected_s:8.1f} s")
    print(f"  {'full matrix from snapshots, local pool':52s} {local_s:8.1f} s   {projected_s / local_s:5.1f}x faster")
    if not args.no_dask:
        with local_cluster(args.workers) as address:
            executor = DaskExecutor(address)
            try:
                dask, dask_s = _timed(lambda: campaign.campaign(cycle, scenarios, executor))
            finally:
                executor.close()
        same = dask["results"] == local["results"]
        label = f"the same on Dask ({args.workers} workers on 127.0.0.1)"
        print(f"  {label:52s} {dask_s:8.1f} s   {dask_s / local_s:5.2f}x the pool's; verdicts equal: {same}")
    bad = sum(r["limit_violations"] for r in local["results"])
    late = [r for r in local["results"] if r["within_ftti"] is False]
    print(f"  limit violations {bad}, detections beyond their FTTI {len(late)}")


if __name__ == "__main__":
    main()
