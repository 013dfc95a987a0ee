"""The float (reference) controller: from T_d to a shaft-torque command per motor.

Traction: the strategy's gamma, each motor's limit at the live V_dc, the
battery's discharge limit.  Braking: the ideal braking distribution (front
share = front axle load share under the demanded deceleration), each axle's
regenerative torque capped by its motors' generating limit and by the
battery's charge acceptance; the friction brakes take the rest (the plant's
brake blending, `plant.simulate`).
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple, Protocol

import numpy as np

from plant import battery
from plant.battery import BatteryState, Pack, pack_of
from plant.jit import kernel, plain
from plant.maps import LossMap, MapArrays, MapSlice, slice_at, slice_dc_power_w
from plant.params import Battery, Driveline, Params
from plant.split import Strategy, optimal_gamma
from plant.vehicle import front_brake_share

_BISECTIONS = 30


class Allocation(NamedTuple):
    front_nm: float  # shaft torque of each front motor (FL = FR with two per axle)
    rear_nm: float  # shaft torque of each rear motor (RL = RR)
    gamma: float  # front share of the traction torque actually applied
    limited: bool  # a motor or battery limit cut the demand


def applied(front_nm: float, rear_nm: float, gamma: float, demand_wheel_nm: float, driveline: Driveline) -> Allocation:
    """Setpoints that came from elsewhere (a firmware VCU) as an `Allocation`; limited when short of the demand."""
    wheel = driveline.motors_per_axle * (driveline.wheel_torque_nm(front_nm) + driveline.wheel_torque_nm(rear_nm))
    return Allocation(front_nm, rear_nm, gamma, abs(wheel - demand_wheel_nm) > 0.01 * abs(demand_wheel_nm) + 1.0)


class Controller(Protocol):
    """What the closed loop needs from a VCU: one allocation per 10 ms step."""

    name: str

    def step(self, demand_wheel_nm: float, live: MapSlice, battery: BatteryState) -> Allocation: ...

    def idle(self, battery: BatteryState) -> None:
        """A step at rest with no demand (the offline loop skips the physics)."""


class Limits(NamedTuple):
    """The float controller's constants, as its kernel (`allocate`) takes them."""

    motors_per_axle: int
    gear_ratio: float
    gear_efficiency: float
    max_speed_rpm: float  # the map's top speed: no traction torque above it (overspeed cut-off)
    wheel_radius_m: float
    mass_kg: float
    front_static_fraction: float
    cg_height_per_wheelbase: float
    aux_w: float
    idle_paper: bool
    optimised: bool  # the strategy (`plant.split.Strategy`)
    fixed_v_dc: float
    # For skipping the battery checks when they cannot bind: the largest loss of one motor anywhere on the map,
    # and the pack's smallest limits over the SOC window where the BMS does not derate (inside its bands the
    # check always runs).
    max_motor_loss_w: float
    discharge_full_above: float
    charge_full_below: float
    min_discharge_limit_w: float
    min_charge_limit_w: float


class FloatController:
    """float64 reference: the exact gamma_opt search and the loss map's power."""

    name = "float"

    def __init__(self, params: Params, lm: LossMap, strategy: Strategy, idle_paper: bool, aux_w: float) -> None:
        self.arrays = lm.arrays
        self.pack = pack_of(params.battery)
        v, d = params.vehicle, params.driveline
        self.limits = Limits(
            d.motors_per_axle, d.gear_ratio, d.gear_efficiency, params.motor.max_speed_rpm, v.wheel_radius_m, v.mass_kg,
            v.front_static_fraction, v.cg_height_m / v.wheelbase_m, aux_w, idle_paper, strategy.optimised,
            strategy.fixed_v_dc, lm.max_motor_loss_w, *_full_limits(params.battery),
        )  # fmt: skip
        self._plain = plain(self.limits), plain(self.arrays), plain(self.pack)

    def idle(self, battery: BatteryState) -> None:
        return None

    def step(self, demand_wheel_nm: float, live: MapSlice, battery: BatteryState) -> Allocation:
        return Allocation(*_allocate(*self._plain, demand_wheel_nm, tuple(live), battery.soc))


@functools.lru_cache(maxsize=16)
def _full_limits(b: Battery) -> tuple[float, float, float, float]:
    """The SOC window where the BMS does not derate (above the floor's band, below the ceiling's) and the pack's
    smallest discharge and charge limits over it: a pack's fact, worked out once (a sweep makes a controller a
    run)."""
    pack = pack_of(b)
    discharge_full_above = b.soc_floor + b.soc_derate_band
    charge_full_below = b.soc_ceiling - b.soc_derate_band
    socs = np.linspace(discharge_full_above, 1.0, 1001)
    min_discharge = min(battery.discharge_limit_w(pack, float(x)) for x in socs)
    socs = np.linspace(0.0, charge_full_below, 1001)
    min_charge = min(battery.charge_limit_w(pack, float(x)) for x in socs)
    return discharge_full_above, charge_full_below, min_discharge, min_charge


@kernel
def _allocate(
    c: tuple, m: tuple, pack: tuple, demand_wheel_nm: float, live: tuple, soc: float
) -> tuple[float, float, float, bool]:
    """`allocate` from Python, its records plain (`plant.jit.plain`)."""
    return allocate(Limits(*c), MapArrays(*m), Pack(*pack), demand_wheel_nm, MapSlice(*live), soc)


@kernel
def allocate(
    c: Limits, m: MapArrays, pack: Pack, demand_wheel_nm: float, live: MapSlice, soc: float
) -> tuple[float, float, float, bool]:
    """The float controller's step: (front, rear shaft torque, gamma, limited) for a wheel-torque demand."""
    if demand_wheel_nm > 0.0:
        return _traction(c, m, pack, demand_wheel_nm, live, soc)
    if demand_wheel_nm < 0.0 and live.speed_rpm > 0.0:
        return _braking(c, pack, demand_wheel_nm, live, soc)
    return 0.0, 0.0, 0.5, False


@kernel
def _power_w(c: Limits, live: MapSlice, front_nm: float, rear_nm: float) -> float:
    p_front = slice_dc_power_w(live, front_nm, c.idle_paper)
    return c.motors_per_axle * (p_front + slice_dc_power_w(live, rear_nm, c.idle_paper)) + c.aux_w


@kernel
def _scale_to_power(
    c: Limits, live: MapSlice, front: float, rear: float, bound_w: float, at_most: bool
) -> tuple[float, float]:
    """Largest common factor k in [0, 1] with power(k*front, k*rear) <= bound_w (`at_most`), else >= bound_w."""
    lo, hi = 0.0, 1.0
    for _ in range(_BISECTIONS):
        mid = 0.5 * (lo + hi)
        p = _power_w(c, live, mid * front, mid * rear)
        if (p <= bound_w) if at_most else (p >= bound_w):
            lo = mid
        else:
            hi = mid
    return lo * front, lo * rear


@kernel
def _traction(
    c: Limits, m: MapArrays, pack: Pack, demand_wheel_nm: float, live: MapSlice, soc: float
) -> tuple[float, float, float, bool]:
    # above the map's top speed the inverter gives no traction torque (overspeed cut-off)
    limit = live.motoring_limit_nm if live.speed_rpm < c.max_speed_rpm else 0.0
    demand = demand_wheel_nm / (c.gear_ratio * c.gear_efficiency)  # summed over the shafts
    n = c.motors_per_axle
    limited = demand > 2.0 * n * limit
    demand = min(demand, 2.0 * n * limit)
    gamma = 0.5
    if c.optimised:  # gamma_opt from the map at the live V_dc, or at a fixed one (V_norm)
        sl = live if math.isnan(c.fixed_v_dc) else slice_at(m, live.speed_rpm, c.fixed_v_dc)
        gamma = optimal_gamma(sl, demand, n, c.idle_paper, 0.0)[0]
    rear = min((1.0 - gamma) * demand / n, limit)  # honour the rear limit (V_norm maps)
    front = demand / n - rear
    omega = live.speed_rpm * (math.pi / 30.0)
    # an upper bound of the DC power: every motor at the map's largest loss
    bound = (demand * omega + 2.0 * n * c.max_motor_loss_w) / live.inverter_efficiency + c.aux_w
    if bound > c.min_discharge_limit_w or soc < c.discharge_full_above:
        p_max = battery.discharge_limit_w(pack, soc)
        if _power_w(c, live, front, rear) > p_max:
            front, rear = _scale_to_power(c, live, front, rear, p_max, True)
            limited = True
    total = front + rear
    return front, rear, front / total if total > 0 else 0.5, limited


@kernel
def _braking(
    c: Limits, pack: Pack, demand_wheel_nm: float, live: MapSlice, soc: float
) -> tuple[float, float, float, bool]:
    decel = -demand_wheel_nm / (c.wheel_radius_m * c.mass_kg)
    share = front_brake_share(c.front_static_fraction, c.cg_height_per_wheelbase, decel)
    to_shaft = c.gear_efficiency / c.gear_ratio
    cap = live.generating_limit_nm
    n = c.motors_per_axle
    front = max(share * demand_wheel_nm / n * to_shaft, -cap)
    rear = max((1.0 - share) * demand_wheel_nm / n * to_shaft, -cap)
    limited = front == -cap or rear == -cap
    # regeneration returns at most the shaft power (losses only reduce it)
    lowest = n * (front + rear) * live.speed_rpm * (math.pi / 30.0) + c.aux_w
    if lowest < -c.min_charge_limit_w or soc > c.charge_full_below:
        p_min = -battery.charge_limit_w(pack, soc)
        if _power_w(c, live, front, rear) < p_min:
            front, rear = _scale_to_power(c, live, front, rear, p_min, False)
            limited = True
    return front, rear, share, limited
