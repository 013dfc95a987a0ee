"""The CAN FD bus with SecOC against the classical bus (run on demand, not in CI):
`python -m bench.bench_fd [--seconds S] [--controller fixed|c] [--rounds N]`.

Prints, from this one run, side by side: the wall time of a lockstep HIL run over the virtual bus (Manhattan,
vdclink) on the classical bus, on the FD bus without SecOC and with it, in rounds that alternate the three (the
machine's drift lands on each alike), the median of each and the ratios to the classical bus's (target: SecOC
within 1.5x); and the buses' loads at their bit rates (`dbc.busload`).
"""

from __future__ import annotations

import argparse
import secrets
import statistics
import time

from dbc import busload, fd
from firmware_model.calibration import CALIBRATION
from firmware_model.config import VDCLINK
from firmware_model.vcu import Vcu
from firmware_model.wire_layout import SECOC_SENDERS
from hil.bench.bus_config import BusConfig
from hil.bench.run import run_in_process
from plant.cycle import load_shipped
from plant.maps import default_map
from plant.params import DEFAULT


def _vcu(controller: str):
    if controller == "fixed":
        return Vcu(CALIBRATION, VDCLINK)
    from hil.ecu.host_c import CVcu, cached_library

    return CVcu(cached_library(CALIBRATION), VDCLINK)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=None, help="of the cycle (default: the whole cycle)")
    ap.add_argument("--controller", choices=("fixed", "c"), default="c")
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    cycle = load_shipped("manhattan")
    cycle = cycle.truncated(args.seconds) if args.seconds else cycle
    lm = default_map(DEFAULT)
    keys = {sender: secrets.token_bytes(16) for sender in SECOC_SENDERS}
    buses = {"classical": (None, None), "fd": (BusConfig(fd=True), None), "fd+secoc": (BusConfig(fd=True), keys)}
    walls: dict[str, list[float]] = {name: [] for name in buses}
    energy: dict[str, float] = {}
    run_in_process(cycle.truncated(2.0), "vdclink", _vcu(args.controller), args.controller, DEFAULT, lm)  # warm
    for _ in range(args.rounds):
        for name, (bus, secoc_keys) in buses.items():
            t0 = time.perf_counter()
            hil = run_in_process(cycle, "vdclink", _vcu(args.controller), args.controller, DEFAULT, lm, bus=bus,
                                 secoc_keys=secoc_keys, keep_trace=False)  # fmt: skip
            walls[name].append(time.perf_counter() - t0)
            energy[name] = hil.result.energy_kj
    base = statistics.median(walls["classical"])
    print(f"lockstep HIL, {cycle.name} ({cycle.duration_s:.0f} s), vdclink, controller {args.controller}, "
          f"{args.rounds} rounds alternating:")  # fmt: skip
    for name, times in walls.items():
        median = statistics.median(times)
        print(f"  {name:<10} wall {median:7.2f} s (runs {', '.join(f'{t:.2f}' for t in times)}), "
              f"{median / base:.2f}x the classical bus, {energy[name]:.1f} kJ")  # fmt: skip
    print(f"bus load: classical {busload.total_load_pct():.2f} % at {busload.BITRATE // 1000} kbit/s; "
          f"CAN FD with SecOC {busload.total_load_pct(fd.database()):.2f} % at {busload.BITRATE // 1000} / "
          f"{busload.DATA_BITRATE // 1000} kbit/s")  # fmt: skip


if __name__ == "__main__":
    main()
