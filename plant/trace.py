"""A run's per-step record: the figures every run reports, summed as it goes, and the time traces if kept.

A long run that needs only its figures (a comparison, a sweep, a node on the bench) streams its steps through
`TraceRecorder(keep=False)`: its memory then does not grow with the cycle beyond the cycle itself. Kept, the
traces cost 72 B a step (nine float64), 260 MB for the longest cycle a run may take (`plant.cycle`).
"""

from __future__ import annotations

import copy
import math
from array import array
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from plant.jit import kernel
from plant.params import DT_S

F64 = NDArray[np.float64]
COLUMNS = 9  # reference and actual speed (m/s), demand, gamma, front and rear shaft torque, V_dc, SOC, battery power


@dataclass
class Trace:
    time_s: F64
    speed_ref_kmh: F64
    speed_kmh: F64
    demand_nm: F64  # total wheel torque demand T_d
    gamma: F64
    front_nm: F64  # per front motor, shaft
    rear_nm: F64
    v_dc: F64
    soc: F64
    battery_power_w: F64

    def battery_energy_kj(self) -> F64:
        """The battery energy from the first step to the end of each step (kJ)."""
        return np.cumsum(self.battery_power_w * DT_S) / 1e3


@dataclass(frozen=True)
class TraceFigures:
    """What a run reports of its steps, whether or not their traces were kept."""

    steps: int
    distance_km: float  # the actual speed summed over the steps
    soc_end: float  # at the start of the last step (as the trace's last sample)
    vdc_start_v: float
    vdc_min_v: float
    max_speed_error_kmh: float  # |reference - actual|
    max_speed_error_at_s: float  # its first step


# a recorder's figures as a float64 array (`add_row`): steps, speed sum (m/s), last SOC, first and least V_dc,
# largest speed error (m/s) and its step
STEPS, SPEED_SUM, SOC_END, VDC_START, VDC_MIN, MAX_ERROR, MAX_ERROR_STEP = range(7)


def no_figures() -> F64:
    return np.array([0.0, 0.0, math.nan, math.nan, math.inf, 0.0, 0.0])


@kernel
def add_row(fig: F64, row: F64) -> None:
    """One step's row (`COLUMNS` order) into the figures."""
    ref, speed, v_dc = row[0], row[1], row[6]
    if fig[STEPS] == 0:
        fig[VDC_START] = v_dc
    error = abs(ref - speed)
    if error > fig[MAX_ERROR]:
        fig[MAX_ERROR], fig[MAX_ERROR_STEP] = error, fig[STEPS]
    if v_dc < fig[VDC_MIN]:
        fig[VDC_MIN] = v_dc
    fig[SPEED_SUM] += speed
    fig[SOC_END] = row[7]
    fig[STEPS] += 1


class TraceRecorder:
    """Takes one row per step (`add`); `figures()` and, if kept, `trace()` at the end: the rows from step
    `first_step` on (0, unless it was copied without the rows before, `copy`)."""

    def __init__(self, keep: bool = True, fig: F64 | None = None, rows: array | F64 | None = None) -> None:
        """`fig` and `rows`: the figures and the rows (flat, `COLUMNS` a step) of steps already recorded."""
        self.rows = (array("d") if rows is None else rows) if keep else None  # the rows one after the other
        self.first_step = 0
        self.fig = no_figures() if fig is None else fig

    @property
    def steps(self) -> int:
        return int(self.fig[STEPS])

    def add(self, row: tuple[float, ...] | F64) -> None:
        """One step's row, in `COLUMNS` order."""
        add_row(self.fig, np.asarray(row, dtype=np.float64))
        if self.rows is not None:
            self.rows.extend(row)

    def copy(self, keep: bool = True, rows_so_far: bool = True) -> TraceRecorder:
        """The same figures so far; the rows so far too (`rows_so_far`) if it keeps rows (`keep`), else its rows
        start at the next step."""
        new = copy.copy(self)
        new.fig = self.fig.copy()
        if not keep:
            new.rows = None
        elif rows_so_far and self.rows is not None:
            new.rows = array("d", self.rows)
        else:
            new.rows, new.first_step = array("d"), self.steps
        return new

    def figures(self) -> TraceFigures:
        fig = self.fig.tolist()
        return TraceFigures(
            steps=self.steps,
            distance_km=fig[SPEED_SUM] * DT_S / 1e3,
            soc_end=fig[SOC_END],
            vdc_start_v=fig[VDC_START],
            vdc_min_v=fig[VDC_MIN] if self.steps else math.nan,
            max_speed_error_kmh=fig[MAX_ERROR] * 3.6,
            max_speed_error_at_s=fig[MAX_ERROR_STEP] * DT_S,
        )

    def trace(self) -> Trace | None:
        """The kept traces (None when streamed)."""
        if self.rows is None:
            return None
        # a view of the rows, not a copy (the recorder takes no row after this)
        c = np.frombuffer(self.rows, dtype=np.float64).reshape(-1, COLUMNS).T
        return Trace(
            time_s=np.arange(self.first_step, self.steps) * DT_S,
            speed_ref_kmh=c[0] * 3.6,
            speed_kmh=c[1] * 3.6,
            demand_nm=c[2],
            gamma=c[3],
            front_nm=c[4],
            rear_nm=c[5],
            v_dc=c[6],
            soc=c[7],
            battery_power_w=c[8],
        )
