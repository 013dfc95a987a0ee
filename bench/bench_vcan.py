"""Kernel SocketCAN benchmark (run on demand, not in CI), where the kernel has vcan0; on this machine inside the
guest: `shuttle-hil vcan-guest --verbose -- .venv/bin/python bench/bench_vcan.py [--seconds S] [--repeat N]`
(`--verbose` prints the guest's boot time).

Prints, from this one run: the same lockstep HIL run (Manhattan, vdclink, Python firmware, both nodes in this
process) over python-can's virtual bus and over socketcan on vcan0, best of N each, alternating: wall time,
frames/s, and the ratio vcan0 / virtual.
"""

from __future__ import annotations

import argparse
import time

from firmware_model.calibration import CALIBRATION
from firmware_model.config import VDCLINK
from firmware_model.vcu import Vcu
from hil.bench.bus_config import BusConfig
from hil.bench.run import run_in_process
from plant.cycle import load_shipped
from plant.maps import default_map
from plant.params import DEFAULT, DT_S


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=20.0, help="the first S s of the cycle (default 20)")
    ap.add_argument("--repeat", type=int, default=3, help="runs of each bus, alternating (default 3)")
    args = ap.parse_args()
    lm = default_map(DEFAULT)
    cycle = load_shipped("manhattan").truncated(args.seconds)
    buses = {"virtual": BusConfig("virtual"), "socketcan vcan0": BusConfig("socketcan", "vcan0")}
    best: dict[str, tuple[float, int]] = {}
    for _ in range(args.repeat):
        for name, bus in buses.items():
            t0 = time.perf_counter()
            hil = run_in_process(cycle, "vdclink", Vcu(CALIBRATION, VDCLINK), "fixed", DEFAULT, lm, bus=bus)
            wall = time.perf_counter() - t0
            frames = hil.timing["frames_sent"] + hil.timing["frames_received"]
            if name not in best or wall < best[name][0]:
                best[name] = (wall, frames)
    steps = cycle.steps(DT_S)
    for name, (wall, frames) in best.items():
        print(f"lockstep HIL over {name:<16} {steps} steps: {wall:6.1f} s, {frames / wall:8,.0f} frames/s")
    (v_wall, v_frames), (s_wall, s_frames) = best["virtual"], best["socketcan vcan0"]
    print(f"vcan0 / virtual, frames/s: {(s_frames / s_wall) / (v_frames / v_wall):.2f}")


if __name__ == "__main__":
    main()
