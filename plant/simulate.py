"""Offline closed loop at 10 ms: driver -> float controller -> motors -> battery -> vehicle."""

from __future__ import annotations

import math
from collections.abc import Callable, Generator
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from plant import battery
from plant.allocation import Allocation, Controller, FloatController, Limits, allocate
from plant.battery import BatteryModel, BatteryState, Pack, limit_error, pack_of
from plant.cycle import Cycle
from plant.driver import Follower, SpeedFollower, torque_demand_nm
from plant.jit import kernel, plain
from plant.maps import LossMap, MapArrays, MapSlice, default_map, slice_at
from plant.params import DEFAULT, DT_S, Params
from plant.split import make_strategy
from plant.step import (
    EMPTY_AT,
    ENERGIES,
    FULL_AT,
    LIMITED,
    SOC,
    SPEED,
    V_DC,
    Plant,
    initial_state,
    move_step,
    move_step_plain,
    plant_of,
    rest_step,
    rest_step_plain,
)
from plant.trace import COLUMNS, Trace, TraceFigures, TraceRecorder, add_row, no_figures

F64 = NDArray[np.float64]

TRACKING_WARN_KMH = 2.0  # a speed error above this means the cycle was not followed


@dataclass
class Energy:
    """Energies in joules over the run; every loss path has its own account."""

    battery_terminal: float = 0.0  # Eq. 18 (J), measured at the pack terminals
    battery_internal_loss: float = 0.0  # I^2 R_i
    wheel_traction: float = 0.0  # motor power delivered at the wheels
    wheel_braking: float = 0.0  # power taken back at the wheels by regeneration (>= 0)
    friction_brake: float = 0.0
    gear_loss: float = 0.0
    copper_loss: float = 0.0  # Eq. 14
    iron_loss: float = 0.0  # Eq. 15
    inverter_loss: float = 0.0
    aux: float = 0.0
    aero: float = 0.0
    rolling: float = 0.0
    kinetic_end: float = 0.0

    def balance_error_j(self) -> float:
        """Battery energy minus (wheel energy + every loss + auxiliary)."""
        accounted = (
            self.wheel_traction
            - self.wheel_braking
            + self.gear_loss
            + self.copper_loss
            + self.iron_loss
            + self.inverter_loss
            + self.aux
        )
        return self.battery_terminal - accounted


@dataclass
class SimResult:
    vehicle: str  # its name
    vehicle_sha: str  # `Params.sha` of the values the run used
    cycle: str
    strategy: str
    idle_loss: str
    controller: str
    aux_w: float
    soc0: float
    energy: Energy
    trace: Trace | None  # None when the run streamed its steps (`keep_trace=False`)
    figures: TraceFigures
    limited_steps: int
    params_chain_efficiency: float  # inverter x gear efficiency of this run
    warnings: list[str] = field(default_factory=list)

    @property
    def distance_km(self) -> float:
        return self.figures.distance_km

    @property
    def energy_kj(self) -> float:
        return self.energy.battery_terminal / 1e3

    @property
    def km_per_kwh(self) -> float:
        kwh = self.energy.battery_terminal / 3.6e6
        return self.distance_km / kwh if kwh > 0 else math.inf

    @property
    def max_speed_error_kmh(self) -> float:
        return self.figures.max_speed_error_kmh

    def summary(self) -> dict[str, float]:
        f = self.figures
        return {
            "energy_kj": self.energy_kj,
            "km_per_kwh": self.km_per_kwh,
            "soc_end": f.soc_end,
            "vdc_start_v": f.vdc_start_v,
            "vdc_min_v": f.vdc_min_v,
            "wheel_traction_kj": self.energy.wheel_traction / 1e3,
            "wheel_braking_kj": self.energy.wheel_braking / 1e3,
            "friction_brake_kj": self.energy.friction_brake / 1e3,
            "max_speed_error_kmh": self.max_speed_error_kmh,
        }


class StepRequest(NamedTuple):
    """What the plant shows its controller at the start of a 10 ms step."""

    k: int
    demand_nm: float  # the driver's total wheel torque demand T_d
    live: MapSlice | None  # the motors at their speed and the V_dc of the previous step; None at rest, no demand
    battery: BatteryState  # as measured on the previous step
    speed_rpm: float  # motor speed (every motor's: no slip)
    actual_nm: tuple[float, float]  # shaft torque of a front and a rear motor on the previous step
    dc_current_a: tuple[float, float]  # DC-link current of a front and a rear inverter on the previous step


class PlantOutcome(NamedTuple):
    energy: Energy
    trace: Trace | None  # None when streamed
    figures: TraceFigures
    limited_steps: int
    empty_at_s: float | None = None  # when the pack first ran empty (it then gives nothing)
    full_at_s: float | None = None  # when it was first full (it then takes nothing)


class PlantState(NamedTuple):
    """Everything the plant carries into step k, its demand already asked of the driver: `plant_loop` started
    from it runs on from step k as the loop it was taken from, bit for bit."""

    k: int
    demand_nm: float
    driver_integral_m: float
    x: F64  # the step's state (`plant.step`): vehicle, battery, last torques and currents, energy accounts
    recorder: TraceRecorder


class _TakeState:
    """Sent instead of an allocation: the loop answers with its `PlantState` and waits for the allocation."""


TAKE_STATE = _TakeState()
PlantLoop = Generator[StepRequest | PlantState, Allocation | _TakeState | None, PlantOutcome]


def checked_aux_w(params: Params, soc0: float, aux_w: float | None) -> float:
    """Refuse an initial SOC or auxiliary load a run cannot start from; the auxiliary load in W (default: the
    vehicle's `[auxiliary]`)."""
    aux_w = params.auxiliary.power_w if aux_w is None else aux_w
    if not 0.0 <= soc0 <= 1.0:  # also rejects NaN
        raise ValueError(f"--soc0 must be within 0..1, got {soc0}")
    if not (math.isfinite(aux_w) and aux_w >= 0.0):
        raise ValueError(f"--aux-w must be a finite power >= 0 W, got {aux_w}")
    ocv_v = BatteryModel(params.battery).ocv_v(soc0)
    most_w = ocv_v * ocv_v / (4.0 * params.battery.internal_resistance_ohm)  # Eq. 25's largest power
    if aux_w >= most_w:
        raise ValueError(f"--aux-w {aux_w:g} W is more than the pack gives at SOC {soc0:.0%} ({most_w / 1e3:.1f} kW)")
    return aux_w


def plant_loop(
    cycle: Cycle,
    idle_paper: bool,
    soc0: float,
    aux_w: float,
    params: Params,
    lm: LossMap,
    keep_trace: bool = True,
    start: PlantState | None = None,
    until_step: int | None = None,
    stop_when: Callable[[int, float], bool] | None = None,
) -> PlantLoop:
    """The plant, one 10 ms step per request: it yields a `StepRequest` and takes the controller's `Allocation`
    (anything at rest; nothing is applied there) back through `send`, until the cycle ends (or before step
    `until_step`). Without `keep_trace` the steps are streamed into the run's figures and not kept
    (`plant.trace`). Sent `TAKE_STATE` instead of an allocation, it answers with its `PlantState` at that
    request; started from one (`start`, with the `soc0` it was taken with) it runs on from there.
    `stop_when(k, speed_ms)`, asked before each step, ends the run before step k when true.

    The HIL's plant node and the offline loop with any controller step this loop; the offline loop with the
    float controller runs the same kernels in one compiled call (`offline_float`).
    """
    pack, plant = pack_of(params.battery), plant_of(params, idle_paper, aux_w)
    driver = SpeedFollower(params.vehicle, params.driver, DT_S)
    to_rpm = params.motor_rpm_per_ms
    v_ref = cycle.resampled_ms(DT_S).tolist()
    n = len(v_ref) - 1 if until_step is None else min(len(v_ref) - 1, until_step)
    if start is None:
        k0, pending_demand = 0, None
        recorder = TraceRecorder(keep_trace)
        x = initial_state(*BatteryModel(params.battery).initial(soc0, aux_w))
    else:
        k0, pending_demand, driver.integral_m, x = start.k, start.demand_nm, start.driver_integral_m, start.x.copy()
        recorder = start.recorder.copy(keep_trace)
    row = np.empty(COLUMNS)
    plant_t, pack_t = plain(plant), plain(pack)
    load_kernels(params, lm)
    for k in range(k0, n):
        speed, soc, v_dc, current, front_nm, rear_nm, front_a, rear_a = x[:8].tolist()
        if stop_when is not None and stop_when(k, speed):
            break
        ref = v_ref[k]
        if pending_demand is None:
            demand = driver.torque_demand_nm(ref, v_ref[k + 1], speed)
        else:  # the first step from a state: its demand was asked before it was taken
            demand, pending_demand = pending_demand, None
        resting = speed == 0.0 and demand == 0.0
        live = None if resting else lm.at(speed * to_rpm, v_dc)  # V_dc as measured on the previous step
        alloc = yield StepRequest(
            k, demand, live, BatteryState(soc, v_dc, current), 0.0 if resting else live.speed_rpm,
            (front_nm, rear_nm), (front_a, rear_a),
        )  # fmt: skip
        while alloc is TAKE_STATE:
            alloc = yield PlantState(k, demand, driver.integral_m, x.copy(), recorder.copy())
        if resting:
            ok = rest_step_plain(plant_t, pack_t, x, row, k, ref)
        else:
            front, rear, gamma, limited = alloc
            ok = move_step_plain(
                plant_t, pack_t, x, row, k, ref, demand, tuple(live), front, rear, float(gamma), bool(limited)
            )
        recorder.add(row)
        if not ok:
            raise limit_error(pack.r_ohm, battery.ocv_v(pack, soc), float(row[8]))
    return _outcome(x, recorder, params)


def load_kernels(params: Params, lm: LossMap) -> None:
    """Calls each kernel a plant step and its bus frames use, on scratch data, with the argument types of
    `plant_loop`: compiled (a machine's first run, about 15 s) or loaded from numba's cache now, not in the
    first steps (a stall in real time; a peer's timeout across processes). The HIL's plant node calls it before
    its start handshake."""
    plant, pack = plain(plant_of(params, True, 0.0)), plain(pack_of(params.battery))
    v_norm = params.battery.nominal_voltage_v
    x, row = initial_state(0.5, v_norm, 0.0), np.empty(COLUMNS)
    SpeedFollower(params.vehicle, params.driver, DT_S).torque_demand_nm(0.0, 0.0, 0.0)
    live = lm.at(0.0, v_norm)
    rest_step_plain(plant, pack, x.copy(), row, 0, 0.0)
    move_step_plain(plant, pack, x.copy(), row, 0, 0.0, 0.0, tuple(live), 0.0, 0.0, 0.5, False)
    TraceRecorder(keep=False).add(row)
    params.driveline.wheel_torque_nm(0.0)  # the allocation a VCU's commands make (`plant.allocation.applied`)
    bms = BatteryModel(params.battery)  # the BMS's frames (`hil.bench.plant_signals`)
    for limit in (bms.discharge_limit_w, bms.charge_limit_w, bms.discharge_current_limit_a, bms.charge_current_limit_a):
        limit(0.5)


def offline_float(
    cycle: Cycle, strategy: str, idle_loss: str, soc0: float, aux_w: float, params: Params, lm: LossMap,
    keep_trace: bool = True,
) -> PlantOutcome:  # fmt: skip
    """`plant_loop` stepped by `FloatController`, compiled whole: the same kernels, the same result."""
    idle_paper = idle_loss == "paper"
    controller = FloatController(
        params, lm, make_strategy(strategy, idle_loss, params), idle_paper, aux_w
    )
    pack, plant = controller.pack, plant_of(params, idle_paper, aux_w)
    v_ref = cycle.resampled_ms(DT_S)
    x = initial_state(*BatteryModel(params.battery).initial(soc0, aux_w))
    fig = no_figures()
    rows = np.empty((len(v_ref) - 1 if keep_trace else 0, COLUMNS))
    follower, last = SpeedFollower(params.vehicle, params.driver, DT_S).constants, np.empty(COLUMNS)
    steps = _offline(
        v_ref, x, fig, rows, last, follower, plant, pack, lm.arrays, controller.limits, params.motor_rpm_per_ms
    )
    if steps < len(v_ref) - 1:  # the pack could not give a step's power
        raise limit_error(pack.r_ohm, battery.ocv_v(pack, float(x[SOC])), float(last[8]))
    return _outcome(x, TraceRecorder(keep_trace, fig, rows.reshape(-1)), params)


@kernel
def _offline(
    v_ref: F64, x: F64, fig: F64, rows: F64, last: F64, follower: Follower, plant: Plant, pack: Pack,
    maps: MapArrays, limits: Limits, to_rpm: float,
) -> int:  # fmt: skip
    """`plant_loop`'s steps with `allocate` as the controller, each row into `rows` (when it has one a step)
    and `last`; the steps run (fewer than the cycle's when the pack could not give a step's power)."""
    integral_m = 0.0
    keep = rows.shape[0] > 0
    for k in range(v_ref.shape[0] - 1):
        speed, ref = x[SPEED], v_ref[k]
        demand, integral_m = torque_demand_nm(follower, integral_m, ref, v_ref[k + 1], speed)
        row = rows[k] if keep else last
        if speed == 0.0 and demand == 0.0:
            ok = rest_step(plant, pack, x, row, k, ref)
        else:
            live = slice_at(maps, speed * to_rpm, x[V_DC])
            front, rear, gamma, limited = allocate(limits, maps, pack, demand, live, x[SOC])
            ok = move_step(plant, pack, x, row, k, ref, demand, live, front, rear, gamma, limited)
        add_row(fig, row)
        if not ok:
            last[:] = row
            return k
    return v_ref.shape[0] - 1


def _outcome(x: F64, recorder: TraceRecorder, params: Params) -> PlantOutcome:
    e = Energy(*x[ENERGIES].tolist())
    speed, empty_at, full_at, limited = float(x[SPEED]), float(x[EMPTY_AT]), float(x[FULL_AT]), int(x[LIMITED])
    e.kinetic_end = 0.5 * params.vehicle.mass_kg * speed * speed
    return PlantOutcome(
        e, recorder.trace(), recorder.figures(), limited, None if math.isnan(empty_at) else empty_at,
        None if math.isnan(full_at) else full_at,
    )  # fmt: skip


def make_result(
    cycle: Cycle, strategy: str, idle_loss: str, controller: str, aux_w: float, soc0: float, params: Params,
    outcome: PlantOutcome,
) -> SimResult:  # fmt: skip
    """A finished plant run as a `SimResult`, with the tracking warning if the cycle was not followed."""
    chain = params.driveline.inverter_efficiency * params.driveline.gear_efficiency
    e, trace, figures, limited_steps, empty_at_s, full_at_s = outcome
    distance_km = figures.distance_km
    result = SimResult(
        params.name,
        params.sha,
        cycle.name,
        strategy,
        idle_loss,
        controller,
        aux_w,
        soc0,
        e,
        trace,
        figures,
        limited_steps,
        chain,
    )
    if empty_at_s is not None:
        result.warnings.append(f"pack empty at t = {empty_at_s:.1f} s: no traction or auxiliary load while empty")
    if full_at_s is not None:
        result.warnings.append(f"pack full at t = {full_at_s:.1f} s: no regeneration while full (friction brakes)")
    if figures.max_speed_error_kmh > TRACKING_WARN_KMH:
        result.warnings.append(
            f"the vehicle could not follow the cycle: speed error up to {figures.max_speed_error_kmh:.1f} km/h "
            f"(at t = {figures.max_speed_error_at_s:.1f} s); distance driven {distance_km:.3f} km "
            f"of the cycle's {cycle.distance_km:.3f} km"
        )
    return result


def simulate(
    cycle: Cycle,
    strategy: str,
    idle_loss: str = "paper",
    soc0: float = 0.20,
    aux_w: float | None = None,
    params: Params = DEFAULT,
    loss_map: LossMap | None = None,
    controller: Controller | None = None,
    keep_trace: bool = True,
) -> SimResult:
    """The offline closed loop; `controller` defaults to the float reference for `strategy`; without
    `keep_trace` the result has its figures and no traces."""
    aux_w = checked_aux_w(params, soc0, aux_w)
    lm = loss_map or default_map(params)
    if controller is None:
        outcome = offline_float(cycle, strategy, idle_loss, soc0, aux_w, params, lm, keep_trace)
        return make_result(cycle, strategy, idle_loss, FloatController.name, aux_w, soc0, params, outcome)
    loop = plant_loop(cycle, idle_loss == "paper", soc0, aux_w, params, lm, keep_trace)
    step, idle = controller.step, controller.idle
    try:
        request = next(loop)
        while True:
            if request.live is None:
                idle(request.battery)
                request = loop.send(None)
            else:
                request = loop.send(step(request.demand_nm, request.live, request.battery))
    except StopIteration as done:
        outcome = done.value
    return make_result(cycle, strategy, idle_loss, controller.name, aux_w, soc0, params, outcome)
