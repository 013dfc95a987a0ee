"""What a SIGKILL costs a bus log (run on demand, not in CI): `python -m bench.crash_loss [--kills N] [--suffix S ...]`.

For each log format, N times: a real-time `shuttle-hil compare --log bus.SUFFIX` killed with SIGKILL at a random
moment 2-6 s into its log; the log read back (`hil.bench.log_read`, torn tails included) and its loss taken as the
kill's wall-clock time minus its last frame's (real-time logs are stamped with wall-clock time), with the frames
that span covers at the bench's rate. Prints the median and the maximum per format, and how many logs were torn,
against the flush policy (`hil.bench.buslog.FLUSH_EVERY_S`).
"""

from __future__ import annotations

import argparse
import random
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from hil.bench.buslog import FLUSH_EVERY_S
from hil.bench.log_read import read_log

BIN = Path(sys.executable).parent


def one_kill(log: Path, rng: random.Random) -> tuple[float, float, bool]:
    """(s of log lost, frames a second in the log, torn) of one killed run."""
    cmd = [str(BIN / "shuttle-hil"), "compare", "--strategy", "uniform", "--clock", "realtime", "--log", str(log),
           "--quiet"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        while not (log.exists() and log.stat().st_size > 0):
            if proc.poll() is not None:
                raise SystemExit(f"compare ended before the kill (rc {proc.returncode})")
            time.sleep(0.02)
        time.sleep(rng.uniform(2.0, 6.0))
        killed_at = time.time()
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    finally:
        proc.kill()
    frames, torn = read_log(log)
    span_s = frames[-1].timestamp - frames[0].timestamp
    return killed_at - frames[-1].timestamp, len(frames) / span_s, torn is not None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kills", type=int, default=20)
    ap.add_argument("--suffix", nargs="+", default=[".log", ".asc", ".log.gz", ".blf"])
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    rng = random.Random(args.seed)
    print(f"flush policy: every {FLUSH_EVERY_S * 1e3:.0f} ms of wall clock; {args.kills} SIGKILLs per format")
    for suffix in args.suffix:
        losses, rates, torn = [], [], 0
        for _ in range(args.kills):
            with tempfile.TemporaryDirectory() as tmp:
                lost_s, rate, was_torn = one_kill(Path(tmp) / f"bus{suffix}", rng)
            losses.append(lost_s)
            rates.append(rate)
            torn += was_torn
        rate = statistics.median(rates)
        med, worst = statistics.median(losses), max(losses)
        print(f"{suffix:<8} lost: median {med * 1e3:6.1f} ms ({med * rate:5.0f} frames), max {worst * 1e3:6.1f} ms "
              f"({worst * rate:5.0f} frames); torn tails {torn} of {args.kills}")  # fmt: skip


if __name__ == "__main__":
    main()
