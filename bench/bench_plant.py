"""Plant benchmarks (run on demand, not in CI): `python bench/bench_plant.py`.

Prints wall times and ratios taken side by side in this one run:
- the full Manhattan cycle at 10 ms for each strategy, against the 1 s target;
- the dq map at 64 x 64 x 8 points, vectorised, against the 0.2 s target and
  against solving the same points one at a time (extrapolated from a sample).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from timing import best_of

from plant import motor as dq
from plant.cycle import load_shipped
from plant.maps import default_map
from plant.params import DEFAULT
from plant.simulate import simulate

SIM_TARGET_S = 1.0
MAP_TARGET_S = 0.2


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()

    t0 = time.perf_counter()
    lm = default_map(DEFAULT)
    build_s = time.perf_counter() - t0
    cycle = load_shipped("manhattan")
    print(f"loss map build (89 x 12 x 161 nodes, once per process): {build_s:.2f} s")
    print(f"{'full Manhattan, 108,900 steps':<34}{'best s':>8}{'/ 1 s target':>14}{'us/step':>9}")
    for strategy in ("uniform", "vnorm", "vdclink"):
        s = best_of(lambda strategy=strategy: simulate(cycle, strategy, "paper", loss_map=lm), args.repeat)
        print(f"  {strategy:<32}{s:>8.2f}{s / SIM_TARGET_S:>14.2f}{s / 108900 * 1e6:>9.1f}")

    speed, torque, v_dc = np.meshgrid(
        np.linspace(0, 4400, 64), np.linspace(-120, 120, 64), np.linspace(70, 105, 8), indexing="ij"
    )
    vec = best_of(lambda: dq.solve(DEFAULT.motor, speed, torque, v_dc), args.repeat)
    sample = 200
    flat = [a.ravel()[:: speed.size // sample][:sample] for a in (speed, torque, v_dc)]
    t0 = time.perf_counter()
    for s, t, v in zip(*flat, strict=True):
        dq.solve(DEFAULT.motor, s, t, v)
    per_point = (time.perf_counter() - t0) / sample
    print(f"{'dq map 64 x 64 x 8 = 32768 points':<34}{'s':>8}{'/ 0.2 s target':>14}")
    print(f"  {'vectorised':<32}{vec:>8.3f}{vec / MAP_TARGET_S:>14.2f}")
    one_by_one = per_point * speed.size
    print(f"  {'one point at a time (extrap.)':<32}{one_by_one:>8.1f}   ratio {one_by_one / vec:.0f}x")


if __name__ == "__main__":
    main()
