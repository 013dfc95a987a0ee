"""SIGTERM to a running command, many times, at random moments (run on demand, not in CI):
`python -m bench.sigterm_stress [--runs N] [--late S] [--clock lockstep|realtime] [--log SUFFIX] [--load K]`.

Each run starts `shuttle-hil compare --strategy uniform --log bus.SUFFIX --quiet` with faulthandler on, waits a
random 0.3-6 s (from the start: imports, loading and the run itself are all hit), sends SIGTERM and waits for the
exit (a signal before `main` installs its handler, during the imports, ends the process at once by the default
action: counted apart). A run not ended `--late` s after the signal gets SIGABRT, on which faulthandler writes
every thread's stack to its stderr; that stderr is kept. Runs that end with anything but 143 and the one line
"terminated", or with an "Exception ignored" report (a Terminated raised inside a finaliser and lost there), are
printed with their stderr.
`--load K` keeps K busy-looping processes beside it. Prints the exit times' median and maximum, and the outliers.
"""

from __future__ import annotations

import argparse
import os
import random
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BIN = Path(sys.executable).parent
EXPECTED = "shuttle-hil: terminated"


def one_run(rng: random.Random, late_s: float, clock: str, suffix: str) -> tuple[float, int, str, float]:
    """(s from SIGTERM to exit, exit code, stderr, s after start the signal was sent)."""
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [str(BIN / "shuttle-hil"), "compare", "--strategy", "uniform", "--clock", clock, "--log",
               str(Path(tmp) / f"bus{suffix}"), "--quiet"]  # fmt: skip
        env = {**os.environ, "PYTHONFAULTHANDLER": "1"}
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env)
        at_s = rng.uniform(0.3, 6.0)
        time.sleep(at_s)
        sent = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        try:
            _, err = proc.communicate(timeout=late_s)
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGABRT)  # faulthandler: every thread's stack on stderr
            _, err = proc.communicate(timeout=60)
        return time.monotonic() - sent, proc.returncode, err, at_s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--late", type=float, default=5.0, help="s after SIGTERM a run counts as hung")
    ap.add_argument("--clock", choices=("lockstep", "realtime"), default="lockstep")
    ap.add_argument("--log", default=".log", help="the log's suffix")
    ap.add_argument("--load", type=int, default=1, help="busy processes beside the runs")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    rng = random.Random(args.seed)
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(args.load)]
    exits, odd, early = [], [], 0
    try:
        for i in range(args.runs):
            took_s, code, err, at_s = one_run(rng, args.late, args.clock, args.log)
            exits.append(took_s)
            if code == -signal.SIGTERM and not err.strip():  # before `main` took SIGTERM: the default action
                early += 1  # ends the process at once, while it imports (it holds nothing yet)
            elif code != 143 or err.strip() != EXPECTED:
                odd.append((i, at_s, took_s, code, err))
                print(f"run {i}: SIGTERM at {at_s:.2f} s, exit {code} after {took_s:.2f} s:\n{err}", flush=True)
    finally:
        for hog in hogs:
            hog.kill()
    print(f"{args.runs} runs ({args.clock}, {args.log}, load {args.load}): exit after SIGTERM median "
          f"{statistics.median(exits):.3f} s, max {max(exits):.3f} s; {early} during start-up (default action); "
          f"{len(odd)} odd")  # fmt: skip


if __name__ == "__main__":
    main()
