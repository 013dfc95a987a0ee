"""Plant benchmarks (run on demand, not in CI): `python bench/bench_plant.py`.

Prints wall times and ratios taken side by side in this one run:
- the full Manhattan cycle at 10 ms for each strategy, against the 0.5 s target: the offline loop compiled
  whole (`simulate`, the default) beside the same run stepped by the Python generator (`plant_loop`, as the HIL
  steps it) over the same kernels;
- the kernels' first call in a fresh process: compiled, or loaded from numba's cache (`plant.jit`);
- the dq map at 64 x 64 x 8 points, vectorised, against the 0.2 s target and
  against solving the same points one at a time (extrapolated from a sample).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from timing import best_of

from plant import motor as dq
from plant.allocation import FloatController
from plant.cycle import load_shipped
from plant.maps import default_map
from plant.params import DEFAULT
from plant.simulate import simulate
from plant.split import make_strategy

SIM_TARGET_S = 0.5
MAP_TARGET_S = 0.2


def _controller(lm, strategy: str) -> FloatController:
    """The float controller `simulate` builds, made here to step it by the Python generator."""
    split = make_strategy(strategy, "paper", DEFAULT)
    return FloatController(DEFAULT, lm, split, True, DEFAULT.auxiliary.power_w)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()

    t0 = time.perf_counter()
    lm = default_map(DEFAULT)
    build_s = time.perf_counter() - t0
    cycle = load_shipped("manhattan")
    print(f"loss map build (89 x 12 x 161 nodes, once per process): {build_s:.2f} s")
    t0 = time.perf_counter()
    for strategy in ("uniform", "vnorm"):  # both loops, every kernel
        ctrl = _controller(lm, strategy)
        simulate(cycle.truncated(60.0), strategy, "paper", loss_map=lm)
        simulate(cycle.truncated(60.0), strategy, "paper", loss_map=lm, controller=ctrl)
    first_s = time.perf_counter() - t0
    print(f"kernels' first call in this process (compiled, or loaded from numba's cache): {first_s:.2f} s")
    head = f"{'full Manhattan, 108,900 steps':<34}{'compiled s':>11}{'/ 0.5 s':>9}{'us/step':>9}"
    print(f"{head}{'stepped s':>11}{'ratio':>7}")
    for strategy in ("uniform", "vnorm", "vdclink"):
        ctrl = _controller(lm, strategy)
        s = best_of(lambda strategy=strategy: simulate(cycle, strategy, "paper", loss_map=lm), args.repeat)
        g = best_of(lambda strategy=strategy, c=ctrl: simulate(cycle, strategy, "paper", loss_map=lm, controller=c), 1)
        print(f"  {strategy:<32}{s:>11.3f}{s / SIM_TARGET_S:>9.2f}{s / 108900 * 1e6:>9.2f}{g:>11.2f}{g / s:>7.1f}")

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
