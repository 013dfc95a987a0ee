"""Offline closed loop at 10 ms: driver -> float controller -> motors -> battery -> vehicle."""

from __future__ import annotations

import math
from collections.abc import Callable, Generator
from dataclasses import dataclass, field
from typing import NamedTuple

from plant import vehicle as veh
from plant.allocation import Allocation, Controller, FloatController
from plant.battery import BatteryModel, BatteryState
from plant.cycle import Cycle
from plant.driver import SpeedFollower
from plant.maps import LossMap, MapSlice, default_map, inverter_dc_power_w
from plant.params import DEFAULT, DT_S, Params
from plant.split import make_strategy
from plant.trace import Trace, TraceFigures, TraceRecorder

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
    speed_rpm: float  # motor speed (all four: no slip)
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
    speed_ms: float
    battery: BatteryState
    actual_nm: tuple[float, float]
    dc_current_a: tuple[float, float]
    limited_steps: int
    energy_j: tuple[float, ...]  # the accounts summed so far, in `Energy`'s order (kinetic_end aside)
    empty_at_s: float | None
    full_at_s: float | None
    recorder: TraceRecorder


class _TakeState:
    """Sent instead of an allocation: the loop answers with its `PlantState` and waits for the allocation."""


TAKE_STATE = _TakeState()
PlantLoop = Generator[StepRequest | PlantState, Allocation | _TakeState | None, PlantOutcome]


def checked_aux_w(params: Params, soc0: float, aux_w: float | None) -> float:
    """Refuse an initial SOC or auxiliary load a run cannot start from; the auxiliary load in W (default: the
    driveline's)."""
    aux_w = params.driveline.aux_power_w if aux_w is None else aux_w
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

    The same physics serves the offline loop (`simulate`) and the HIL's plant node.
    """
    battery = BatteryModel(params.battery)
    driver = SpeedFollower(params.vehicle, DT_S)
    vp = params.vehicle
    radius, mass = vp.wheel_radius_m, vp.mass_kg
    driveline = params.driveline
    gear = driveline.gear_ratio
    to_rpm = params.motor_rpm_per_ms
    eta_inv = driveline.inverter_efficiency
    r_i = params.battery.internal_resistance_ohm

    v_ref = cycle.resampled_ms(DT_S).tolist()
    n = len(v_ref) - 1 if until_step is None else min(len(v_ref) - 1, until_step)
    road = veh.LevelRoad(vp)
    roll_n = road.roll_n
    # energy accounts (J), summed as plain floats: this loop is the hot path
    if start is None:
        k0, pending_demand = 0, None
        recorder = TraceRecorder(keep_trace)
        state = battery.initial(soc0, aux_w)
        speed = 0.0
        limited_steps = 0
        actual, currents = (0.0, 0.0), (0.0, 0.0)
        e_batt = e_internal = e_traction = e_braking = e_friction = 0.0
        e_gear = e_cu = e_fe = e_inv = e_aero = e_roll = e_aux = 0.0
        empty_at_s: float | None = None
        full_at_s: float | None = None
    else:
        k0, pending_demand, driver.integral_m, speed, state, actual, currents, limited_steps = start[:8]
        e_batt, e_internal, e_traction, e_braking, e_friction, e_gear, e_cu, e_fe, e_inv, e_aux, e_aero, e_roll = (
            start.energy_j
        )
        empty_at_s, full_at_s = start.empty_at_s, start.full_at_s
        recorder = start.recorder.copy(keep_trace)
    record = recorder.add
    lm.at(0.0, state.v_dc)  # builds the map's lazy tables now, not at the first moving step (a stall in real time)
    for k in range(k0, n):
        if stop_when is not None and stop_when(k, speed):
            break
        ref = v_ref[k]
        if pending_demand is None:
            demand = driver.torque_demand_nm(ref, v_ref[k + 1], speed)
        else:  # the first step from a state: its demand was asked before it was taken
            demand, pending_demand = pending_demand, None
        resting = speed == 0.0 and demand == 0.0
        live = None if resting else lm.at(speed * to_rpm, state.v_dc)  # V_dc as measured on the previous step
        alloc = yield StepRequest(k, demand, live, state, 0.0 if resting else live.speed_rpm, actual, currents)
        while alloc is TAKE_STATE:
            energy = (e_batt, e_internal, e_traction, e_braking, e_friction, e_gear, e_cu, e_fe, e_inv, e_aux,
                      e_aero, e_roll)  # fmt: skip
            alloc = yield PlantState(
                k, demand, driver.integral_m, speed, state, actual, currents, limited_steps, energy,
                empty_at_s, full_at_s, recorder.copy(),
            )  # fmt: skip
        if resting:
            # at rest with no demand: no current, no loss, nothing to split
            actual, currents = (0.0, 0.0), (0.0, 0.0)
            aux_now = aux_w
            if state.soc <= 0.0:  # an empty pack feeds no auxiliary load either (the same rule as when moving)
                aux_now = 0.0
                empty_at_s = k * DT_S if empty_at_s is None else empty_at_s
            record((ref, 0.0, 0.0, 0.5, 0.0, 0.0, state.v_dc, state.soc, aux_now))
            state = battery.step(state, aux_now, DT_S)
            e_batt += aux_now * DT_S
            e_aux += aux_now * DT_S
            e_internal += state.current_a * state.current_a * r_i * DT_S
            continue
        limited_steps += alloc.limited
        # the inverter gives at most what the motor can (a command past the limit is clipped)
        front_nm, rear_nm = live.clip_nm(alloc.front_nm), live.clip_nm(alloc.rear_nm)
        aux_now, empty = aux_w, state.soc <= 0.0
        if empty:  # an empty pack gives nothing: no traction, no auxiliary load (regeneration still charges it)
            front_nm, rear_nm, aux_now = min(front_nm, 0.0), min(rear_nm, 0.0), 0.0
            empty_at_s = k * DT_S if empty_at_s is None else empty_at_s
        elif state.soc >= 1.0:  # a full pack takes nothing: no regeneration (the friction brakes take it all)
            front_nm, rear_nm = max(front_nm, 0.0), max(rear_nm, 0.0)
            full_at_s = k * DT_S if full_at_s is None else full_at_s
        wheel_front = driveline.wheel_torque_nm(front_nm)
        wheel_rear = driveline.wheel_torque_nm(rear_nm)
        motor_wheel = 2.0 * (wheel_front + wheel_rear)
        # brake blending: the friction brakes add what regeneration does not give of a braking demand
        friction_wheel = min(demand - motor_wheel, 0.0) if demand < 0.0 else 0.0
        wheel_total = motor_wheel + friction_wheel
        accel = road.acceleration_ms2(wheel_total / radius, speed)
        speed_next = max(speed + accel * DT_S, 0.0)
        # work over the step at the mean speed (trapezoidal), so that the wheel
        # work equals the change of kinetic energy plus the road load exactly
        omega_w = 0.5 * (speed + speed_next) / radius
        p_dc = 0.0
        p_inverter = []
        for shaft, wheel in ((front_nm, wheel_front), (rear_nm, wheel_rear)):  # x2: left and right
            cu, fe = (0.0, 0.0) if shaft == 0.0 and (idle_paper or empty) else live.losses_w(shaft)  # empty: off
            p_mech = shaft * omega_w * gear
            p_ac = p_mech + cu + fe
            p_in = inverter_dc_power_w(p_ac, eta_inv)
            p_wheel = wheel * omega_w
            p_dc += 2.0 * p_in
            p_inverter.append(p_in)
            if p_wheel >= 0.0:
                e_traction += 2.0 * p_wheel * DT_S
            else:
                e_braking -= 2.0 * p_wheel * DT_S
            e_gear += 2.0 * (p_mech - p_wheel) * DT_S
            e_cu += 2.0 * cu * DT_S
            e_fe += 2.0 * fe * DT_S
            e_inv += 2.0 * (p_in - p_ac) * DT_S
        v_mid = omega_w * radius
        e_friction -= friction_wheel * omega_w * DT_S
        e_aero += road.aero_n(speed) * v_mid * DT_S
        e_roll += roll_n * v_mid * DT_S
        p_batt = p_dc + aux_now
        e_aux += aux_now * DT_S
        record((ref, speed, demand, alloc.gamma, front_nm, rear_nm, state.v_dc, state.soc, p_batt))
        state = battery.step(state, p_batt, DT_S)
        e_batt += p_batt * DT_S
        e_internal += state.current_a * state.current_a * r_i * DT_S
        speed = speed_next
        actual = (front_nm, rear_nm)
        currents = (p_inverter[0] / state.v_dc, p_inverter[1] / state.v_dc)

    e = Energy(
        battery_terminal=e_batt,
        battery_internal_loss=e_internal,
        wheel_traction=e_traction,
        wheel_braking=e_braking,
        friction_brake=e_friction,
        gear_loss=e_gear,
        copper_loss=e_cu,
        iron_loss=e_fe,
        inverter_loss=e_inv,
        aux=e_aux,
        aero=e_aero,
        rolling=e_roll,
    )
    e.kinetic_end = 0.5 * mass * speed * speed
    return PlantOutcome(e, recorder.trace(), recorder.figures(), limited_steps, empty_at_s, full_at_s)


def make_result(
    cycle: Cycle, strategy: str, idle_loss: str, controller: str, aux_w: float, soc0: float, params: Params,
    outcome: PlantOutcome,
) -> SimResult:  # fmt: skip
    """A finished plant run as a `SimResult`, with the tracking warning if the cycle was not followed."""
    chain = params.driveline.inverter_efficiency * params.driveline.gear_efficiency
    e, trace, figures, limited_steps, empty_at_s, full_at_s = outcome
    distance_km = figures.distance_km
    result = SimResult(
        cycle.name, strategy, idle_loss, controller, aux_w, soc0, e, trace, figures, limited_steps, chain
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
    idle_paper = idle_loss == "paper"
    ctrl = controller or FloatController(params, lm, make_strategy(strategy, idle_loss), idle_paper, aux_w)
    loop = plant_loop(cycle, idle_paper, soc0, aux_w, params, lm, keep_trace)
    step, idle = ctrl.step, ctrl.idle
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
    return make_result(cycle, strategy, idle_loss, ctrl.name, aux_w, soc0, params, outcome)
