"""Drive cycles: the shipped Manhattan Bus Cycle, or any `time_s,speed_kmh` CSV."""

from __future__ import annotations

import csv
import hashlib
import math
import re
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from plant.params import DT_S
from plant.user_files import RefusedFileError, read_regular

HEADER = ["time_s", "speed_kmh"]
SHIPPED = {
    "manhattan": "manhattan_bus_cycle.csv",
    "cbd14": "cbd14_cycle.csv",
    "nybus": "nybus_cycle.csv",
    "occ": "occ_cycle.csv",
    "busrte": "busrte_cycle.csv",
}
# Bounds on what a cycle may ask, so that a typo cannot run for days or overflow the wire's integers:
MAX_DURATION_S = 36_000.0  # 10 h, a long shift; a run keeping its traces holds 72 B a 10 ms step (260 MB)
MAX_SPEED_KMH = 1000.0  # far above any road cycle (the bus cannot pass 48.7 km/h; faster is run and warned)
NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?|[+-]?(nan|inf|infinity)", re.IGNORECASE)


class CycleError(ValueError):
    """A cycle file that cannot be used; the message is one line for the user."""


@dataclass(frozen=True)
class Cycle:
    """A speed trace: time from 0 s strictly increasing, at least one 10 ms step long and at most
    `MAX_DURATION_S`; speeds finite, >= 0 and at most `MAX_SPEED_KMH` (checked on construction)."""

    name: str
    time_s: NDArray[np.float64]
    speed_kmh: NDArray[np.float64]

    def __post_init__(self) -> None:
        t, v = np.asarray(self.time_s, dtype=float), np.asarray(self.speed_kmh, dtype=float)
        if t.ndim != 1 or t.shape != v.shape or t.size < 2:
            raise CycleError(f"{self.name}: needs at least two samples of time and speed")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
            raise CycleError(f"{self.name}: time and speed must be finite")
        if t[0] != 0.0 or np.any(np.diff(t) <= 0):
            raise CycleError(f"{self.name}: time must start at 0 s and increase strictly")
        if np.any(v < 0) or np.any(v > MAX_SPEED_KMH):
            raise CycleError(f"{self.name}: speeds must be within 0..{MAX_SPEED_KMH:g} km/h, got up to {v.max():g}")
        if t[-1] < DT_S:
            raise CycleError(f"{self.name}: lasts {t[-1]:g} s, less than one {DT_S * 1e3:g} ms step")
        if t[-1] > MAX_DURATION_S:
            raise CycleError(f"{self.name}: lasts {t[-1]:g} s, more than the {MAX_DURATION_S:g} s a run may take")

    @property
    def duration_s(self) -> float:
        return float(self.time_s[-1])

    @property
    def sha(self) -> str:
        """The first 16 hex digits of the SHA-256 of its samples (float64): the trace as a run drove it."""
        t, v = np.asarray(self.time_s, dtype="<f8"), np.asarray(self.speed_kmh, dtype="<f8")
        return hashlib.sha256(t.tobytes() + v.tobytes()).hexdigest()[:16]

    @property
    def distance_km(self) -> float:
        return float(np.trapezoid(self.speed_kmh / 3.6, self.time_s) / 1e3)

    def truncated(self, duration_s: float | None) -> Cycle:
        """The first `duration_s` seconds (the whole cycle for None)."""
        if duration_s is None or duration_s >= self.duration_s:
            return self
        if not duration_s > 0:
            raise CycleError(f"--duration must be positive, got {duration_s}")
        if duration_s < DT_S:
            raise CycleError(f"--duration must be at least one step, {DT_S:g} s, got {duration_s:g}")
        t = np.append(self.time_s[self.time_s < duration_s], duration_s)
        return Cycle(self.name, t, np.interp(t, self.time_s, self.speed_kmh))

    def steps(self, dt_s: float) -> int:
        """How many steps of dt_s the cycle lasts (`resampled_ms` gives one more point: both ends)."""
        return round(self.duration_s / dt_s)

    def resampled_ms(self, dt_s: float) -> NDArray[np.float64]:
        """Reference speed in m/s at every step k*dt_s, k = 0..duration/dt_s."""
        n = self.steps(dt_s)
        return np.interp(np.arange(n + 1) * dt_s, self.time_s, self.speed_kmh) / 3.6


def decimal(cell: str) -> float:
    """A decimal number as a CSV or a user writes it (Python's float() would also take '1_0' as 10); else
    ValueError."""
    if not NUMBER.fullmatch(cell.strip()):
        raise ValueError(cell)
    return float(cell)


def parse(text: str, name: str) -> Cycle:
    rows = list(csv.reader(text.removeprefix("\ufeff").splitlines()))  # a byte-order mark is no part of the header
    if not rows or [c.strip() for c in rows[0]] != HEADER:
        got = ",".join(rows[0]) if rows else "an empty file"
        raise CycleError(f"{name}: the header must be 'time_s,speed_kmh', got '{got}'")
    values = []
    for line_no, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != 2:
            raise CycleError(f"{name}:{line_no}: expected 2 columns, got {len(row)}")
        try:
            t, v = decimal(row[0]), decimal(row[1])
        except ValueError:
            raise CycleError(f"{name}:{line_no}: not a number: '{','.join(row)}'") from None
        if not (math.isfinite(t) and math.isfinite(v)):
            raise CycleError(f"{name}:{line_no}: time and speed must be finite, got '{','.join(row)}'")
        if v < 0:
            raise CycleError(f"{name}:{line_no}: speed must not be negative, got {v} km/h")
        values.append((t, v))
    if len(values) < 2:
        raise CycleError(f"{name}: needs at least two samples")
    arr = np.array(values)
    if arr[0, 0] != 0.0:
        raise CycleError(f"{name}: time must start at 0 s, got {arr[0, 0]}")
    if np.any(np.diff(arr[:, 0]) <= 0):
        line_no = int(np.argmax(np.diff(arr[:, 0]) <= 0)) + 3
        raise CycleError(f"{name}:{line_no}: time must increase strictly")
    return Cycle(name, arr[:, 0].copy(), arr[:, 1].copy())


MAX_FILE_BYTES = 64 << 20  # a cycle file: 10 hours at 10 Hz is a few MB; beyond this it is not one


def load_file(path: str | Path) -> Cycle:
    """A cycle from a regular file of at most MAX_FILE_BYTES (`plant.user_files`)."""
    p = Path(path)
    try:
        text = read_regular(p, MAX_FILE_BYTES, "a cycle file").decode("utf-8")
    except FileNotFoundError:
        raise CycleError(f"cycle file not found: {p}") from None
    except RefusedFileError as exc:
        raise CycleError(f"cycle file {p}: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise CycleError(f"cannot read cycle file {p}: {exc}") from None
    return parse(text, p.name)


def load_shipped(name: str) -> Cycle:
    if name not in SHIPPED:
        raise CycleError(f"unknown cycle '{name}' (shipped: {', '.join(SHIPPED)})")
    text = resources.files("plant.data").joinpath(SHIPPED[name]).read_text(encoding="utf-8")
    return parse(text, name)
