"""The plant's 10 ms step (motors -> battery -> vehicle) as kernels on one state array, for both loops
(`plant.simulate`: the Python generator the HIL steps, and the compiled offline loop).

The state `x` (float64, `N_STATE`) holds what a step carries to the next: vehicle speed, the battery as
measured, the last shaft torques and DC currents, the limited-step count, when the pack was first empty or full
(NaN: never), and the energy accounts (J) in `plant.simulate.Energy`'s order. A step writes its trace row
(`plant.trace.COLUMNS`) into `row` and returns False, the state untouched from the battery on, when the pack
cannot give the power asked (Eq. 25 has no current for it).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from plant import battery
from plant.battery import Pack
from plant.jit import kernel
from plant.maps import MapSlice, clip_nm, inverter_dc_power_w, slice_losses_w
from plant.params import DT_S, Params, wheel_torque_nm
from plant.vehicle import LevelRoad, level_acceleration_ms2, level_aero_n, level_road

F64 = NDArray[np.float64]

SPEED, SOC, V_DC, CURRENT, ACTUAL_FRONT, ACTUAL_REAR, CURRENT_FRONT, CURRENT_REAR = range(8)  # as `StepRequest` shows
LIMITED, EMPTY_AT, FULL_AT = range(8, 11)
# the energy accounts, `Energy`'s order
E_BATTERY, E_INTERNAL, E_TRACTION, E_BRAKING, E_FRICTION, E_GEAR, E_CU, E_FE, E_INVERTER, E_AUX, E_AERO, E_ROLL = range(
    11, 23
)
ENERGIES = slice(E_BATTERY, E_ROLL + 1)
N_STATE = 23


class Plant(NamedTuple):
    """The step's constants."""

    road: LevelRoad
    motors_per_axle: int
    wheel_radius_m: float
    gear_ratio: float
    gear_efficiency: float
    inverter_efficiency: float
    idle_paper: bool  # a motor commanded exactly 0 Nm draws nothing (the paper's Eq. 21)
    aux_w: float


def plant_of(params: Params, idle_paper: bool, aux_w: float) -> Plant:
    d = params.driveline
    return Plant(
        level_road(params.vehicle), d.motors_per_axle, params.vehicle.wheel_radius_m, d.gear_ratio, d.gear_efficiency,
        d.inverter_efficiency, idle_paper, aux_w,
    )  # fmt: skip


def initial_state(soc: float, v_dc: float, current_a: float) -> F64:
    x = np.zeros(N_STATE)
    x[SOC], x[V_DC], x[CURRENT] = soc, v_dc, current_a
    x[EMPTY_AT] = x[FULL_AT] = math.nan
    return x


@kernel
def _put_row(
    row: F64, ref_ms: float, speed_ms: float, demand_nm: float, gamma: float, front_nm: float, rear_nm: float,
    v_dc: float, soc: float, battery_w: float,
) -> None:  # fmt: skip
    """A step's row in `plant.trace.COLUMNS` order (V_dc and SOC as measured at its start)."""
    row[0], row[1], row[2], row[3], row[4] = ref_ms, speed_ms, demand_nm, gamma, front_nm
    row[5], row[6], row[7], row[8] = rear_nm, v_dc, soc, battery_w


@kernel
def _draw(pack: Pack, x: F64, power_w: float) -> bool:
    """The pack gives `power_w` for one step (Eq. 25-26): its state and the battery's energy accounts."""
    soc, v_dc, current = battery.step(pack, x[SOC], power_w, DT_S)
    if math.isnan(current):
        return False
    x[SOC], x[V_DC], x[CURRENT] = soc, v_dc, current
    x[E_BATTERY] += power_w * DT_S
    x[E_INTERNAL] += current * current * pack.r_ohm * DT_S
    return True


@kernel
def rest_step(c: Plant, pack: Pack, x: F64, row: F64, k: int, ref_ms: float) -> bool:
    """At rest with no demand: no current, no loss, nothing to split; the auxiliary load alone."""
    x[ACTUAL_FRONT] = x[ACTUAL_REAR] = x[CURRENT_FRONT] = x[CURRENT_REAR] = 0.0
    aux_now = c.aux_w
    if x[SOC] <= 0.0:  # an empty pack feeds no auxiliary load either (the same rule as when moving)
        aux_now = 0.0
        if math.isnan(x[EMPTY_AT]):
            x[EMPTY_AT] = k * DT_S
    _put_row(row, ref_ms, 0.0, 0.0, 0.5, 0.0, 0.0, x[V_DC], x[SOC], aux_now)
    x[E_AUX] += aux_now * DT_S
    return _draw(pack, x, aux_now)


@kernel
def move_step(
    c: Plant, pack: Pack, x: F64, row: F64, k: int, ref_ms: float, demand_nm: float, live: MapSlice,
    front_cmd_nm: float, rear_cmd_nm: float, gamma: float, limited: bool,
) -> bool:  # fmt: skip
    """A step under way: the commanded shaft torques (`live`: the motors at this step's speed and V_dc) through
    inverter, gear, brake blending and road (Eq. 1-7), the DC power drawn from the pack."""
    speed = x[SPEED]
    x[LIMITED] += limited
    # the inverter gives at most what the motor can (a command past the limit is clipped)
    front_nm, rear_nm = clip_nm(live, front_cmd_nm), clip_nm(live, rear_cmd_nm)
    aux_now, empty = c.aux_w, x[SOC] <= 0.0
    if empty:  # an empty pack gives nothing: no traction, no auxiliary load (regeneration still charges it)
        front_nm, rear_nm, aux_now = min(front_nm, 0.0), min(rear_nm, 0.0), 0.0
        if math.isnan(x[EMPTY_AT]):
            x[EMPTY_AT] = k * DT_S
    elif x[SOC] >= 1.0:  # a full pack takes nothing: no regeneration (the friction brakes take it all)
        front_nm, rear_nm = max(front_nm, 0.0), max(rear_nm, 0.0)
        if math.isnan(x[FULL_AT]):
            x[FULL_AT] = k * DT_S
    wheel_front = wheel_torque_nm(c.gear_ratio, c.gear_efficiency, front_nm)
    wheel_rear = wheel_torque_nm(c.gear_ratio, c.gear_efficiency, rear_nm)
    motor_wheel = c.motors_per_axle * (wheel_front + wheel_rear)
    # brake blending: the friction brakes add what regeneration does not give of a braking demand
    friction_wheel = min(demand_nm - motor_wheel, 0.0) if demand_nm < 0.0 else 0.0
    accel = level_acceleration_ms2(c.road, (motor_wheel + friction_wheel) / c.wheel_radius_m, speed)
    speed_next = max(speed + accel * DT_S, 0.0)
    # work over the step at the mean speed (trapezoidal), so that the wheel
    # work equals the change of kinetic energy plus the road load exactly
    omega_w = 0.5 * (speed + speed_next) / c.wheel_radius_m
    p_front = _motor_pair(c, live, x, front_nm, wheel_front, omega_w, empty)
    p_rear = _motor_pair(c, live, x, rear_nm, wheel_rear, omega_w, empty)
    v_mid = omega_w * c.wheel_radius_m
    x[E_FRICTION] -= friction_wheel * omega_w * DT_S
    x[E_AERO] += level_aero_n(c.road, speed) * v_mid * DT_S
    x[E_ROLL] += c.road.roll_n * v_mid * DT_S
    p_batt = c.motors_per_axle * p_front + c.motors_per_axle * p_rear + aux_now
    x[E_AUX] += aux_now * DT_S
    _put_row(row, ref_ms, speed, demand_nm, gamma, front_nm, rear_nm, x[V_DC], x[SOC], p_batt)
    if not _draw(pack, x, p_batt):
        return False
    x[SPEED] = speed_next
    x[ACTUAL_FRONT], x[ACTUAL_REAR] = front_nm, rear_nm
    x[CURRENT_FRONT], x[CURRENT_REAR] = p_front / x[V_DC], p_rear / x[V_DC]
    return True


@kernel
def rest_step_plain(c: tuple, pack: tuple, x: F64, row: F64, k: int, ref_ms: float) -> bool:
    """`rest_step` from Python, its records plain (`plant.jit.plain`)."""
    return rest_step(Plant(LevelRoad(*c[0]), *c[1:]), Pack(*pack), x, row, k, ref_ms)


@kernel
def move_step_plain(
    c: tuple, pack: tuple, x: F64, row: F64, k: int, ref_ms: float, demand_nm: float, live: tuple,
    front_cmd_nm: float, rear_cmd_nm: float, gamma: float, limited: bool,
) -> bool:  # fmt: skip
    """`move_step` from Python, its records plain (`plant.jit.plain`)."""
    plant = Plant(LevelRoad(*c[0]), *c[1:])
    return move_step(
        plant, Pack(*pack), x, row, k, ref_ms, demand_nm, MapSlice(*live), front_cmd_nm, rear_cmd_nm, gamma, limited
    )


@kernel
def _motor_pair(
    c: Plant, live: MapSlice, x: F64, shaft_nm: float, wheel_nm: float, omega_w: float, empty: bool
) -> float:
    """An axle's motors at one shaft torque over the step: the DC power of one, the energy of all."""
    cu, fe = (0.0, 0.0) if shaft_nm == 0.0 and (c.idle_paper or empty) else slice_losses_w(live, shaft_nm)
    p_mech = shaft_nm * omega_w * c.gear_ratio
    p_ac = p_mech + cu + fe
    p_in = inverter_dc_power_w(p_ac, c.inverter_efficiency)
    p_wheel = wheel_nm * omega_w
    n = c.motors_per_axle
    if p_wheel >= 0.0:
        x[E_TRACTION] += n * p_wheel * DT_S
    else:
        x[E_BRAKING] -= n * p_wheel * DT_S
    x[E_GEAR] += n * (p_mech - p_wheel) * DT_S
    x[E_CU] += n * cu * DT_S
    x[E_FE] += n * fe * DT_S
    x[E_INVERTER] += n * (p_in - p_ac) * DT_S
    return p_in
