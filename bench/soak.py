"""Long runs (run on demand, not in CI; tests/test_soak.py runs a short one):
`python -m bench.soak [--hours H] [--clock lockstep|realtime] [--log SUFFIX] [--controller fixed|c]`.

One HIL run in this process (both nodes, virtual bus, vdclink) over the Manhattan cycle repeated to H hours (the
cycle bound is 10 h), from SOC 0.95, the plant's traces streamed into the run's figures (`keep_trace=False`), the
bus logged to a temporary file. At 1, 10 and 60 minutes of cycle and every hour after it prints the resident
memory (now and peak), the wall time and the log's size; at the end the frames logged and (candump) the size
they predict. Real time also prints the clock's drift (the phase of the plant's step ends on their 10 ms grid,
the last 1000 steps against the first 1000) and the deadlines missed.
"""

from __future__ import annotations

import argparse
import collections
import resource
import tempfile
import time
from pathlib import Path

import numpy as np

from firmware_model.calibration import CALIBRATION
from firmware_model.config import VDCLINK
from firmware_model.vcu import Vcu
from hil.bench.run import run_in_process
from plant.cycle import MAX_DURATION_S, Cycle, load_shipped
from plant.maps import default_map
from plant.params import DEFAULT, DT_S

MARKS_MIN = (1, 10, 60)
PHASE_STEPS = 1000  # real time: the steps at each end whose phase on the 10 ms grid is compared


def repeated(cycle: Cycle, hours: float) -> Cycle:
    """`cycle` again and again to `hours` (at most the cycle bound), each repeat from its own start."""
    span_s = min(hours * 3600.0, MAX_DURATION_S)
    n = int(np.ceil(span_s / cycle.duration_s))
    t = np.concatenate([cycle.time_s[:-1] + i * cycle.duration_s for i in range(n)] + [[n * cycle.duration_s]])
    v = np.concatenate([cycle.speed_kmh[:-1]] * n + [cycle.speed_kmh[-1:]])
    keep = t < span_s  # cut at the span before the cycle is made (it refuses more than the bound)
    return Cycle(f"{cycle.name} x{n}", np.append(t[keep], span_s), np.append(v[keep], np.interp(span_s, t, v)))


def rss_mb() -> tuple[float, float]:
    """(resident now, peak) in MB."""
    with open("/proc/self/statm") as f:
        now_pages = int(f.read().split()[1])
    return now_pages * resource.getpagesize() / 1e6, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 / 1e6


def predicted_bytes(frames: int, log: Path) -> float:
    """A candump line's length for the mean frame of the run so far: measured over the log's first 10,000 lines
    (their lengths only depend on the DBC's DLCs and the time stamp's digits), times the frames logged."""
    with log.open("rb") as f:
        lines = [len(f.readline()) for _ in range(10_000)]
    lines = [n for n in lines if n]
    return frames * sum(lines) / len(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=10.0)
    ap.add_argument("--clock", choices=("lockstep", "realtime"), default="lockstep")
    ap.add_argument("--log", default=".log", help="the log's suffix")
    ap.add_argument("--controller", choices=("fixed", "c"), default="fixed")
    args = ap.parse_args()
    cycle = repeated(load_shipped("manhattan"), args.hours)
    lm = default_map(DEFAULT)
    vcu = Vcu(CALIBRATION, VDCLINK)
    if args.controller == "c":
        from hil.ecu.host_c import CVcu, cached_library

        vcu = CVcu(cached_library(CALIBRATION), VDCLINK)
    marks = sorted({*MARKS_MIN, *range(120, int(cycle.duration_s / 60) + 1, 60)})
    steps_at = {round(m * 60 / DT_S): m for m in marks}
    state = {"k": 0, "wall0": time.monotonic()}
    first: list[float] = []  # real time: the monotonic time of the plant's first and last steps (their phase)
    last: collections.deque[float] = collections.deque(maxlen=PHASE_STEPS)
    print(f"{cycle.name}: {cycle.duration_s / 3600:.2f} h of cycle, {args.clock}, log {args.log}; "
          f"RSS at start {rss_mb()[0]:.0f} MB")  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / f"bus{args.log}"

        def progress() -> None:
            state["k"] += 1
            if state["k"] <= PHASE_STEPS:
                first.append(time.monotonic())
            last.append(time.monotonic())
            minute = steps_at.get(state["k"])
            if minute is not None:
                now, peak = rss_mb()
                size = log.stat().st_size
                print(f"  {minute:4d} min of cycle: RSS {now:7.1f} MB (peak {peak:7.1f}), wall "
                      f"{time.monotonic() - state['wall0']:7.1f} s, log {size / 1e6:8.1f} MB", flush=True)  # fmt: skip

        hil = run_in_process(
            cycle, "vdclink", vcu, args.controller, DEFAULT, lm, soc0=0.95, clock=args.clock, log_path=log,
            progress=progress, keep_trace=False,
        )  # fmt: skip
        frames, size = hil.timing["log"]["frames"], log.stat().st_size
        now, peak = rss_mb()
        line = (f"done: RSS {now:.1f} MB (peak {peak:.1f}); {hil.result.distance_km:.1f} km, {frames} frames logged, "
                f"{size / 1e6:.1f} MB")  # fmt: skip
        if args.log == ".log":
            line += f" (predicted {predicted_bytes(frames, log) / 1e6:.1f} MB)"
        print(line)
        if args.clock == "realtime":
            t0 = first[0]
            phase = [(np.asarray(ts) - t0 + DT_S / 2) % DT_S - DT_S / 2 for ts in (first, last)]  # off the grid
            drift_ms = (np.median(phase[1]) - np.median(phase[0])) * 1e3
            print(f"clock: {state['k']} plant steps over {last[-1] - t0:.1f} s, phase drift of the last "
                  f"{PHASE_STEPS} steps' ends against the first's {drift_ms:+.3f} ms; "
                  f"{hil.timing['deadline_misses']} deadline misses")  # fmt: skip


if __name__ == "__main__":
    main()
