"""What a gamma table costs in energy against the exact optimisation, measured on a drive cycle.

For every traction step of a trace (motor speed, wheel demand, V_dc of a
float `vdclink` run) the motors' loss at the table's gamma is compared
with the loss at the exact gamma_opt of Eq. 24; the difference, summed over
the steps and taken through the inverter, is the energy the table costs.
Lookups compared: `cell` (the firmware's: the cell's centre value, a shift
per axis) and `trilinear` (node values interpolated: gamma is then neither 0
nor 0.5 across the step of gamma_opt).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from dbc.scaling import Scales
from firmware_model import lookup
from firmware_model.calib import Calibration, TableFormat
from firmware_model.config import VDCLINK
from plant.cycle import load_shipped
from plant.gamma_tables import Steps, build, demand_nm, speed_rpm, steps, table_format, vdc_v
from plant.maps import LossMap
from plant.params import DEFAULT, DT_S, Params
from plant.simulate import SimResult, simulate
from plant.split import optimal_gamma, split_loss_w

# the table resolutions compared (also `shuttle-hil sweep --tables`): name -> the shifts (2^shift wire LSBs a
# cell) it changes from the vehicle's own format; each changed axis keeps the span the vehicle's covers
FORMAT_SHIFTS: dict[str, dict[str, int]] = {
    "shipped": {},
    "demand-64nm": {"demand": 8},
    "speed-64rpm-demand-64nm": {"speed": 8, "demand": 8},
    "vdc-10.24v": {"vdc": 10},
    "coarse-x2": {"speed": 10, "demand": 10, "vdc": 10},
}
# (name, lookup, resolution): the shipped table first
SWEEP = (
    ("shipped", "cell", "shipped"),
    ("shipped, interpolated", "trilinear", "shipped"),
    ("demand 64 Nm", "cell", "demand-64nm"),
    ("speed 64 rpm, demand 64 Nm", "cell", "speed-64rpm-demand-64nm"),
    ("V_dc 10.24 V", "cell", "vdc-10.24v"),
    ("all axes x2 coarser", "cell", "coarse-x2"),
)


def resolution(base: TableFormat, name: str) -> TableFormat:
    """The format `name` of `FORMAT_SHIFTS` for a vehicle whose own is `base`: cells of 2^shift LSBs, as many as
    cover the span of the base's axis (the shuttle's 35 speed cells of 128 rpm: 70 of 64 rpm, 18 of 512 rpm)."""
    fmt = base
    for axis, shift in FORMAT_SHIFTS[name].items():
        cells = -(-getattr(base, f"{axis}_cells") * (1 << getattr(base, f"{axis}_shift")) // (1 << shift))
        fmt = fmt._replace(**{f"{axis}_shift": shift, f"{axis}_cells": cells})
    return fmt


class Cost(NamedTuple):
    name: str
    lookup: str
    fmt: TableFormat
    flash_bytes: int  # of the V_dc-dependent gamma table
    extra_energy_j: float  # DC energy above the exact optimisation over the trace
    extra_pct: float  # of the run's battery energy


def _points(run: SimResult, params: Params) -> list[tuple[float, float, float]]:
    """(motor rpm, wheel demand Nm, V_dc) of the trace's traction steps."""
    t = run.trace
    to_rpm = params.motor_rpm_per_ms / 3.6  # per km/h
    moving = (t.demand_nm > 0.0) & (t.speed_kmh > 0.0)
    return list(zip((t.speed_kmh * to_rpm)[moving], t.demand_nm[moving], t.v_dc[moving], strict=True))


def _trilinear(cal: Calibration, st: Steps, lm: LossMap, idle_paper: bool, to_shaft: float, n: int):
    f = cal.fmt
    nodes = np.empty((f.speed_cells + 1, f.vdc_cells + 1, f.demand_cells + 1))
    for i in range(f.speed_cells + 1):
        for j in range(f.vdc_cells + 1):
            sl = lm.at(speed_rpm(f, st, i), vdc_v(f, st, j))
            for k in range(f.demand_cells + 1):
                # demand node 0 stands for "just above zero" (at zero nothing is split)
                d = demand_nm(f, st, max(k, 0.05)) * to_shaft
                nodes[i, j, k] = optimal_gamma(sl, d, n, idle_paper)[0]

    def gamma(rpm: float, demand: float, vdc: float) -> float:
        pos = []
        for x, step, n in (
            (rpm, speed_rpm(f, st, 1), f.speed_cells),
            (vdc - vdc_v(f, st, 0), vdc_v(f, st, 1) - vdc_v(f, st, 0), f.vdc_cells),
            (demand, demand_nm(f, st, 1), f.demand_cells),
        ):
            u = min(max(x / step, 0.0), n - 1e-9)
            pos.append((int(u), u - int(u)))
        (i, a), (j, b), (k, c) = pos
        cube = nodes[i : i + 2, j : j + 2, k : k + 2]
        return float(np.einsum("ijk,i,j,k", cube, [1 - a, a], [1 - b, b], [1 - c, c]))

    return gamma


def measure(
    run: SimResult, lm: LossMap, fmt: TableFormat, method: str = "cell", params: Params = DEFAULT, name: str = ""
) -> Cost:
    idle_paper = run.idle_loss == "paper"
    cal = build(lm, params, fmt, run.idle_loss)
    st = steps(Scales(*cal.wire_steps))
    dl = params.driveline
    to_shaft = 1.0 / (dl.gear_ratio * dl.gear_efficiency)
    if method == "cell":

        def gamma(rpm: float, demand: float, vdc: float) -> float:
            raw = lookup.gamma_raw(
                cal,
                VDCLINK,
                round(rpm / float(st.speed_rpm)),
                round(vdc / float(st.vdc_v)),
                round(demand / float(st.demand_nm)),
            )
            return raw * float(st.gamma)
    elif method == "trilinear":
        gamma = _trilinear(cal, st, lm, idle_paper, to_shaft, dl.motors_per_axle)
    else:
        raise ValueError(f"unknown lookup '{method}' (cell, trilinear)")
    extra_w_steps = 0.0
    for rpm, demand, vdc in _points(run, params):
        sl = lm.at(rpm, vdc)
        shaft = demand * to_shaft
        n = dl.motors_per_axle
        exact = split_loss_w(sl, shaft, optimal_gamma(sl, shaft, n, idle_paper)[0], n, idle_paper)
        extra_w_steps += split_loss_w(sl, shaft, gamma(rpm, demand, vdc), n, idle_paper) - exact
    extra_j = extra_w_steps * DT_S / dl.inverter_efficiency
    return Cost(name, method, fmt, len(cal.gamma_vdclink), extra_j, 100.0 * extra_j / run.energy.battery_terminal)


def sweep(
    lm: LossMap, idle_loss: str = "paper", params: Params = DEFAULT, progress: Callable[[], object] | None = None
) -> list[Cost]:
    """`SWEEP` measured on the float vdclink run of Manhattan at 20 % SOC; `progress()` after each table."""
    run = simulate(load_shipped("manhattan"), "vdclink", idle_loss, 0.20, params=params, loss_map=lm)
    base = table_format(params, lm)
    costs = []
    for name, method, tables in SWEEP:
        costs.append(measure(run, lm, resolution(base, tables), method, params, name))
        if progress is not None:
            progress()
    return costs


def report(costs: list[dict[str, Any]]) -> str:
    lines = [
        "lookup energy cost against the exact gamma_opt (Manhattan, vdclink, 20 % SOC):",
        f"  {'table':<28}{'lookup':<11}{'flash':>8}{'extra J':>10}{'of cycle':>10}",
    ]
    for c in costs:
        lines.append(
            f"  {c['name']:<28}{c['lookup']:<11}{c['flash_bytes']:>6} B{c['extra_energy_j']:>10.0f}"
            f"{c['extra_pct']:>9.4f}%"
        )
    return "\n".join(lines)
