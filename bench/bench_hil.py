"""HIL benchmarks (run on demand, not in CI): `python bench/bench_hil.py [--seconds S] [--realtime S]`.

Prints, from this one run:
- the raw frame rate of python-can's virtual bus (send on one Bus, receive on another, one thread);
- a lockstep HIL run over the virtual bus (Manhattan, vdclink, Python firmware): wall time, steps/s,
  frames/s and their ratio to the raw rate (target: full cycle <= 30 s, ratio >= 0.5);
- a real-time run: p99 cycle-time jitter, deadline misses, command latency p99
  (targets over 60 s: jitter <= 1 ms, no miss, latency <= 2 ms), beside what a bare
  10 ms sleeper in a process of its own saw over the same time (the machine's own stalls).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time

import can

from firmware_model.calibration import CALIBRATION
from firmware_model.config import VDCLINK
from firmware_model.vcu import Vcu
from hil.bench.run import run_in_process
from plant.cycle import load_shipped
from plant.maps import default_map
from plant.params import DEFAULT


def raw_frame_rate(n: int = 100_000) -> float:
    a = can.Bus(interface="virtual", channel="bench-raw")
    b = can.Bus(interface="virtual", channel="bench-raw")
    msg = can.Message(arbitration_id=0x120, data=bytes(8), is_extended_id=False)
    t0 = time.perf_counter()
    for _ in range(n):
        a.send(msg)
        b.recv(0.0)
    rate = n / (time.perf_counter() - t0)
    a.shutdown()
    b.shutdown()
    return rate


SLEEPER = """
import sys, time
n = int(float(sys.argv[1]) * 100); start = time.monotonic(); woke = []
for k in range(1, n + 1):
    d = start + k * 0.01 - time.monotonic()
    if d > 0:
        time.sleep(d)
    woke.append(time.monotonic())
off = sorted(abs(b - a - 0.01) for a, b in zip(woke, woke[1:]))
late = sum(b - a > 0.011 for a, b in zip(woke, woke[1:]))
print(f"{off[int(0.99 * len(off))] * 1e3:.3f} {off[-1] * 1e3:.2f} {late}")
"""


def sleeper(seconds: float) -> subprocess.Popen[str]:
    """A process that only sleeps to 10 ms deadlines: its cycle jitter p99 and worst (ms), cycles over 11 ms,
    measured as the HIL measures its messages."""
    return subprocess.Popen([sys.executable, "-c", SLEEPER, str(seconds)], stdout=subprocess.PIPE, text=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=None, help="lockstep: the first S s of the cycle (default all)")
    ap.add_argument("--realtime", type=float, default=60.0, help="real-time run length, s (0: skip)")
    args = ap.parse_args()
    lm = default_map(DEFAULT)
    cycle = load_shipped("manhattan").truncated(args.seconds)

    raw = raw_frame_rate()
    t0 = time.perf_counter()
    hil = run_in_process(cycle, "vdclink", Vcu(CALIBRATION, VDCLINK), "fixed", DEFAULT, lm)
    wall = time.perf_counter() - t0
    steps = hil.timing["vcu_steps"]
    frames = hil.timing["frames_sent"] + hil.timing["frames_received"]
    print(f"raw virtual bus: {raw:,.0f} frames/s")
    print(
        f"lockstep HIL, {steps} steps: {wall:.1f} s ({wall / steps * 1e6:.0f} us/step, {steps / wall:,.0f} steps/s), "
        f"{frames / wall:,.0f} frames/s = {frames / wall / raw:.2f} x raw"
    )
    if args.realtime > 0:
        probe = sleeper(args.realtime)
        rt = run_in_process(
            load_shipped("manhattan").truncated(args.realtime), "vdclink", Vcu(CALIBRATION, VDCLINK), "fixed",
            DEFAULT, lm, clock="realtime",
        )  # fmt: skip
        t = rt.timing
        jitter = max(m["jitter_p99_ms"] for m in t["messages"].values())
        print(
            f"real time, {args.realtime:.0f} s: cycle jitter p99 (worst message) {jitter:.3f} ms, deadline misses "
            f"{t['deadline_misses']}, command latency p50 {t['latency_ms']['p50']:.3f} ms, "
            f"p99 {t['latency_ms']['p99']:.3f} ms"
        )
        p99, worst, late = probe.communicate()[0].split()
        print(f"the machine meanwhile, a bare 10 ms sleeper: cycle jitter p99 {p99} ms, max {worst} ms, {late} late")


if __name__ == "__main__":
    main()
