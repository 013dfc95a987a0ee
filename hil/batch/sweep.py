"""Parameter sweeps of the offline loop: the product of vehicles, cycles, initial SOC, auxiliary load, pack
resistance, idle-loss convention, controller, table resolution (the fixed controller's;
`plant.table_cost.FORMAT_SHIFTS`) and strategy, one `plant.simulate.simulate` run a row, on one executor.  The
load and resistance axes are either lists or None: each vehicle's own.

The loss map (motor, driveline and pack window) is built once per vehicle; the firmware's calibration once per
vehicle, pack resistance, idle-loss convention and table format (`hil.ecu.fixed_controller.calibration_for`);
both reach the workers once, as the executor's shared data.  The float controller has no tables: its rows say
"none".  Each row has the axes' values and the fields of `shuttle-hil sim --json` for its strategy;
`benefit_pct` is against the uniform split of the same point but its strategy (None when the sweep has no
uniform run for it).
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from firmware_model.calib import Calibration
from hil.batch.executor import DaskExecutor, Executor, Task
from plant.cycle import Cycle
from plant.maps import LossMap, default_map
from plant.params import Params

CONTROLLERS = ("float", "fixed")
NO_TABLES = "none"  # the float controller's table resolution
# the table's columns in order, each with its meaning: one row a run (tests/test_sweep.py holds a real table's
# header to these; the documentation's column page is made from them)
COLUMNS = {
    "vehicle": "the vehicle's name (`--vehicle`)",
    "cycle": "the drive cycle's name (`--cycle`, `--cycle-file`)",
    "soc0": "initial state of charge, 0-1 (`--soc0`)",
    "aux_w": "auxiliary load, W (`--aux-w`)",
    "battery_r_mohm": "the pack's internal resistance, mOhm (`--battery-r-mohm`; the vehicle's own by default)",
    "idle_loss": "the idle-motor convention, paper or physical (`--idle-loss`)",
    "controller": "float (the plant's optimiser) or fixed (the Python firmware) (`--controller`)",
    "tables": "the firmware's table resolution (`--tables`; none for float)",
    "strategy": "uniform, vnorm or vdclink (`--strategy`)",
    "energy_kj": "battery energy J over the cycle, kJ",
    "km_per_kwh": "distance over battery energy, km/kWh",
    "soc_end": "state of charge at the end, 0-1",
    "vdc_start_v": "DC-link voltage at the start, V",
    "vdc_min_v": "lowest DC-link voltage, V",
    "wheel_traction_kj": "energy delivered at the wheels, kJ",
    "wheel_braking_kj": "energy recovered at the wheels by regeneration, kJ",
    "friction_brake_kj": "energy taken by the friction brakes, kJ",
    "max_speed_error_kmh": "largest gap between the bus and the cycle, km/h",
    "distance_km": "distance driven, km",
    "warnings": "the run's warnings, joined by '; ' (empty if none)",
    "benefit_pct": "km/kWh gain over the uniform run of the same point, % (empty for a point without one)",
}


@dataclass(frozen=True)
class Point:
    """One run of the sweep: a value of every axis."""

    vehicle: str
    cycle: str
    soc0: float
    aux_w: float
    battery_r_mohm: float
    idle_loss: str
    controller: str
    tables: str
    strategy: str

    @property
    def label(self) -> str:
        """Every axis, numbers exactly (a retry note's and a journal's name for the run)."""
        return (f"{self.vehicle} {self.cycle} SOC {self.soc0!r} aux {self.aux_w!r} W R {self.battery_r_mohm!r} mOhm "
                f"{self.idle_loss} {self.controller} {self.tables} {self.strategy}")  # fmt: skip

    @property
    def group(self) -> tuple:
        """Every axis but the strategy: the runs a benefit compares."""
        return dataclasses.astuple(self)[:-1]


@dataclass(frozen=True)
class Grid:
    vehicles: dict[str, Params]
    cycles: dict[str, Cycle]
    soc0: Sequence[float]
    aux_w: Sequence[float] | None  # None: each vehicle's own
    battery_r_mohm: Sequence[float] | None
    idle_loss: Sequence[str]
    controller: Sequence[str]
    strategy: Sequence[str]
    tables: Sequence[str] = ("shipped",)  # for the fixed controller

    def loads_w(self, name: str) -> Sequence[float]:
        return [self.vehicles[name].auxiliary.power_w] if self.aux_w is None else self.aux_w

    def resistances_mohm(self, name: str) -> Sequence[float]:
        own = self.vehicles[name].battery.internal_resistance_ohm * 1e3
        return [own] if self.battery_r_mohm is None else self.battery_r_mohm

    def points(self) -> list[Point]:
        out = []
        for name in self.vehicles:
            axes = ((name,), self.cycles, self.soc0, self.loads_w(name), self.resistances_mohm(name), self.idle_loss)
            out += self._points(axes)
        return out

    def _points(self, axes: tuple) -> list[Point]:
        out = []
        for values in itertools.product(*axes):
            for controller in self.controller:
                tables = self.tables if controller == "fixed" else (NO_TABLES,)
                out += [Point(*values, controller, t, s) for t in tables for s in self.strategy]
        return out


def params_for(vehicle: Params, r_mohm: float) -> Params:
    return vehicle.with_battery_resistance(r_mohm / 1e3)


@dataclass(frozen=True)
class Shared:
    """What every run needs, built once and sent once to each worker."""

    vehicles: dict[str, Params]
    cycles: dict[str, Cycle]
    maps: dict[str, LossMap]  # a vehicle's
    calibrations: dict[tuple[str, float, str, str], Calibration]  # (vehicle, resistance, idle loss, tables) ->


def _run(shared: Shared, point: Point) -> dict[str, Any]:
    """One row: the axes and what `sim --json` reports of its strategy."""
    from plant.simulate import simulate

    params = params_for(shared.vehicles[point.vehicle], point.battery_r_mohm)
    controller = None
    if point.controller == "fixed":  # the firmware's imports (python-can among them) only when it runs
        from dbc.scaling import Scales
        from hil.ecu.fixed_controller import FixedController, VcuBuild

        cal = shared.calibrations[(point.vehicle, point.battery_r_mohm, point.idle_loss, point.tables)]
        vcu = VcuBuild("fixed", cal).make(point.strategy)
        controller = FixedController(vcu, params, Scales(*cal.wire_steps), "fixed")
    r = simulate(
        shared.cycles[point.cycle], point.strategy, point.idle_loss, point.soc0, point.aux_w, params,
        shared.maps[point.vehicle], controller, keep_trace=False,
    )  # fmt: skip
    return {**dataclasses.asdict(point), **r.summary(), "distance_km": r.distance_km, "warnings": r.warnings}


def run(
    grid: Grid,
    executor: Executor | DaskExecutor,
    progress: Callable[[], None] | None = None,
    on_retry: Callable[[Task, str], None] | None = None,
    done: Mapping[int, dict[str, Any]] | None = None,
    on_result: Callable[[int, str, dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Every point of the grid, in the grid's order, with `benefit_pct`. `done`: the rows of points already run,
    by index (a resumed sweep, `hil.batch.journal`): not run again; `on_result(i, label, row)` as each finishes."""
    from hil.ecu.fixed_controller import calibration_for
    from plant.gamma_tables import table_format
    from plant.table_cost import resolution

    maps = {name: default_map(v) for name, v in grid.vehicles.items()}
    cals = {}
    for name, vehicle in grid.vehicles.items() if "fixed" in grid.controller else ():
        for r_mohm, idle, tables in itertools.product(grid.resistances_mohm(name), grid.idle_loss, grid.tables):
            fmt = None if tables == "shipped" else resolution(table_format(vehicle, maps[name]), tables)
            cal = calibration_for(params_for(vehicle, r_mohm), idle, maps[name], fmt)
            cals[(name, r_mohm, idle, tables)] = cal
    points = grid.points()
    done = done or {}
    rows: list[dict[str, Any] | None] = [done.get(i) for i in range(len(points))]
    todo = [i for i in range(len(points)) if i not in done]
    tasks = [Task(points[i].label, (points[i],)) for i in todo]
    for j, row in executor.run(_run, Shared(grid.vehicles, grid.cycles, maps, cals), tasks, on_retry):
        i = todo[j]
        rows[i] = row
        if on_result is not None:
            on_result(i, points[i].label, row)
        if progress is not None:
            progress()
    uniform = {p.group: rows[i] for i, p in enumerate(points) if p.strategy == "uniform"}
    for p, row in zip(points, rows, strict=True):
        ref = uniform.get(p.group)
        ok = ref is not None and ref["km_per_kwh"] > 0.0
        row["benefit_pct"] = 100.0 * (row["km_per_kwh"] / ref["km_per_kwh"] - 1.0) if ok else None
    return rows  # type: ignore[return-value]
