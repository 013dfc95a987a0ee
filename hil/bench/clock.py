"""The bench's clocks and the lockstep tick frames.

Lockstep: first the plant repeats HIL_TICK(START) until the VCU answers
HIL_TICK_ACK(START) (so a node that starts late misses nothing); then, for
each step k, the plant sends its frames, then HIL_TICK(k); the VCU steps on it,
sends its commands, then HIL_TICK_ACK(k); the plant advances on that.
HIL_TICK(END) ends the run.  Real time: each node keeps its own 10 ms
period on the monotonic clock, the next deadline counted from the start (no
drift), and nothing is sent to keep them together.
"""

from __future__ import annotations

import contextlib
import gc
import sys
import time
from collections.abc import Iterator

from firmware_model.wire_layout import BY_NAME

TICK = BY_NAME["HIL_TICK"]
TICK_ACK = BY_NAME["HIL_TICK_ACK"]
END = 0xFFFFFFFF
START = 0xFFFFFFFE
HELLO_EVERY_S = 0.1  # the plant repeats HIL_TICK(START) this often until the VCU answers
VCU_PHASE_S = 0.001  # real time, both nodes in one process: the VCU steps this long after the plant sends
CLOCKS = ("lockstep", "realtime")
PEER_TIMEOUT_S = 5.0  # a node silent this long (wall clock) is taken as dead


class PeerLostError(RuntimeError):
    """The other node stopped talking; the message says which and since when."""


class Periodic:
    """Deadlines start + k * period on the monotonic clock; `wait` sleeps to the next, counting misses."""

    def __init__(self, period_s: float, start: float | None = None) -> None:
        self.period_s = period_s
        self.start = time.monotonic() if start is None else start
        self.k = 0
        self.misses = 0

    def next_deadline(self) -> float:
        return self.start + (self.k + 1) * self.period_s

    def wait(self) -> None:
        """Sleep to the next deadline; more than a period late, skip to the current one (no burst), counting misses."""
        self.k += 1
        delay = self.start + self.k * self.period_s - time.monotonic()
        if delay > 0.0:
            time.sleep(delay)
        elif delay < -self.period_s:
            skipped = int(-delay // self.period_s)
            self.k += skipped
            self.misses += skipped


SWITCH_INTERVAL_S = 2e-4  # real time: a thread that wakes at its deadline waits at most this long for the GIL


@contextlib.contextmanager
def realtime_interpreter(realtime: bool) -> Iterator[None]:
    """Real time: no cyclic garbage collection during the run (a full collection over the run's
    traces stalls the interpreter for a period or more; reference counting still frees memory), and
    a GIL switch interval of 0.2 ms instead of 5 ms, so that a node waking at its deadline while the
    other node's thread computes gets the interpreter within a fraction of a period."""
    if not realtime:
        yield
        return
    was_enabled, interval = gc.isenabled(), sys.getswitchinterval()
    gc.collect()
    gc.disable()
    sys.setswitchinterval(SWITCH_INTERVAL_S)
    try:
        yield
    finally:
        sys.setswitchinterval(interval)
        if was_enabled:
            gc.enable()
