"""What the bench measures of the bus: cycle times per message, command latency, deadline misses.

Arrival times are taken at the receiving node; under the lockstep clock they
are simulated times (each frame at its step), under the real-time clock
monotonic wall-clock times.  Cycle times are checked against the DBC's
GenMsgCycleTime with a +-10 % tolerance.

Memory stays flat however long the run: each message's cycle times and the latencies are summed up as they come
(count, first and last, maximum, late and within-tolerance counts, a histogram in 1 us bins, whence the summary's
percentiles are read to the microsecond). The samples themselves (`arrivals`, `latency_s`, for a report's
figures) are kept unless `keep_samples` is off (a run that streams its traces, `keep_trace=False`).
"""

from __future__ import annotations

from collections import Counter, defaultdict
from typing import Any

from firmware_model.wire_layout import MESSAGES

TOLERANCE = 0.10
BIN_S = 1e-6  # the histograms' bin: percentiles to the microsecond


class Histogram:
    """Counts of values in BIN_S bins, with their maximum: percentiles without the samples."""

    def __init__(self) -> None:
        self.bins: Counter[int] = Counter()
        self.n = 0
        self.max = float("-inf")

    def add(self, value_s: float) -> None:
        self.bins[round(value_s / BIN_S)] += 1
        self.n += 1
        self.max = max(self.max, value_s)

    def percentile_s(self, q: float) -> float:
        """The smallest bin value with at least q percent of the values at or below it."""
        need, seen = q / 100.0 * self.n, 0
        for b in sorted(self.bins):
            seen += self.bins[b]
            if seen >= need:
                return b * BIN_S
        return self.max


class Cycles:
    """One message's arrivals summed up: the cycle times between them against its nominal cycle."""

    def __init__(self, nominal_s: float) -> None:
        self.nominal_s = nominal_s
        self.count = 0
        self.first: float | None = None
        self.last: float | None = None
        self.off = Histogram()  # |cycle - nominal|
        self.max_s = float("-inf")
        self.late = 0
        self.within = 0

    def add(self, t_s: float) -> None:
        if self.last is not None:
            cycle_s = t_s - self.last
            off_s = abs(cycle_s - self.nominal_s)
            self.off.add(off_s)
            self.max_s = max(self.max_s, cycle_s)
            self.late += cycle_s > (1.0 + TOLERANCE) * self.nominal_s
            self.within += off_s <= TOLERANCE * self.nominal_s
        else:
            self.first = t_s
        self.last = t_s
        self.count += 1


class Timing:
    def __init__(self, keep_samples: bool = True) -> None:
        self.keep_samples = keep_samples
        self.arrivals: dict[int, list[float]] = defaultdict(list)  # frame ID -> times (with `keep_samples`)
        self.latency_s: list[float] = []  # (with `keep_samples`)
        self.cycles: dict[int, Cycles | None] = {}  # frame ID -> its cycle times summed up (None: no cycle time)
        self.latency = Histogram()
        self.deadline_misses = 0
        self.sent = 0
        self.received = 0
        self.rejected: dict[str, int] = {}
        self.foreign = 0  # frames of IDs the node does not hear that reached it (socketcan: 0, filtered in the kernel)

    def arrived(self, frame_id: int, t_s: float) -> None:
        """A frame sent or received at `t_s`."""
        cycles = self.cycles.get(frame_id)
        if cycles is None:
            layout = MESSAGES.get(frame_id)
            known = layout is not None and layout.cycle_ms  # else unknown, or sent on an event
            cycles = self.cycles[frame_id] = Cycles(layout.cycle_ms * 1e-3) if known else None
        if cycles is not None:
            cycles.add(t_s)
        if self.keep_samples:
            self.arrivals[frame_id].append(t_s)

    def latency_taken(self, latency_s: float) -> None:
        self.latency.add(latency_s)
        if self.keep_samples:
            self.latency_s.append(latency_s)

    def summary(self) -> dict[str, Any]:
        messages = {}
        for fid, c in sorted(self.cycles.items()):
            if c is None or c.count < 2:
                continue
            steps = c.count - 1
            messages[MESSAGES[fid].name] = {
                "nominal_ms": c.nominal_s * 1e3,
                "mean_ms": (c.last - c.first) / steps * 1e3,
                "jitter_p99_ms": c.off.percentile_s(99) * 1e3,
                "max_ms": c.max_s * 1e3,
                "within_tolerance_pct": 100.0 * c.within / steps,
                "late": c.late,
            }
        lat = self.latency
        return {
            "messages": messages,
            "latency_ms": {
                "p50": lat.percentile_s(50) * 1e3 if lat.n else None,
                "p99": lat.percentile_s(99) * 1e3 if lat.n else None,
                "max": lat.max * 1e3 if lat.n else None,
            },
            # the plant's own overruns and lost acknowledgements, and torque commands later than 110 % of their cycle
            "deadline_misses": self.deadline_misses + messages.get("VCU_TRQ_CMD_FL", {}).get("late", 0),
            "frames_sent": self.sent,
            "frames_received": self.received,
            "frames_rejected": dict(self.rejected),
            "frames_foreign": self.foreign,
        }
