"""What the bench measures of the bus: cycle times per message, command latency, deadline misses.

Arrival times are taken at the receiving node; under the lockstep clock they
are simulated times (each frame at its step), under the real-time clock
monotonic wall-clock times.  Cycle times are checked against the DBC's
GenMsgCycleTime with a +-10 % tolerance.
"""

from __future__ import annotations

from collections import defaultdict
from typing import Any

import numpy as np

from firmware_model.wire_layout import MESSAGES

TOLERANCE = 0.10


class Timing:
    def __init__(self) -> None:
        self.arrivals: dict[int, list[float]] = defaultdict(list)  # frame ID -> times, appended by the node
        self.latency_s: list[float] = []
        self.deadline_misses = 0
        self.sent = 0
        self.received = 0
        self.rejected: dict[str, int] = {}
        self.foreign = 0  # frames of IDs the node does not hear that reached it (socketcan: 0, filtered in the kernel)

    def summary(self) -> dict[str, Any]:
        messages = {}
        for fid, times in sorted(self.arrivals.items()):
            layout = MESSAGES.get(fid)
            if layout is None or not layout.cycle_ms or len(times) < 2:  # unknown, or sent on an event
                continue
            nominal_ms = layout.cycle_ms
            cycle_ms = np.diff(np.asarray(times)) * 1e3
            off = np.abs(cycle_ms - nominal_ms)
            messages[layout.name] = {
                "nominal_ms": nominal_ms,
                "mean_ms": float(np.mean(cycle_ms)),
                "jitter_p99_ms": float(np.percentile(off, 99)),
                "max_ms": float(np.max(cycle_ms)),
                "within_tolerance_pct": float(100.0 * np.mean(off <= TOLERANCE * nominal_ms)),
                "late": int(np.sum(cycle_ms > (1.0 + TOLERANCE) * nominal_ms)),
            }
        lat = np.asarray(self.latency_s) * 1e3
        return {
            "messages": messages,
            "latency_ms": {
                "p50": float(np.percentile(lat, 50)) if lat.size else None,
                "p99": float(np.percentile(lat, 99)) if lat.size else None,
                "max": float(np.max(lat)) if lat.size else None,
            },
            # the plant's own overruns and lost acknowledgements, and torque commands later than 110 % of their cycle
            "deadline_misses": self.deadline_misses + messages.get("VCU_TRQ_CMD_FL", {}).get("late", 0),
            "frames_sent": self.sent,
            "frames_received": self.received,
            "frames_rejected": dict(self.rejected),
            "frames_foreign": self.foreign,
        }
