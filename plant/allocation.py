"""The float (reference) controller: from T_d to four shaft-torque commands.

Traction: the strategy's gamma, each motor's limit at the live V_dc, the
battery's discharge limit.  Braking: the ideal braking distribution (front
share = front axle load share under the demanded deceleration), each axle's
regenerative torque capped by its motors' generating limit and by the
battery's charge acceptance; the friction brakes take the rest (the plant's
brake blending, `plant.simulate`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple, Protocol

import numpy as np

from plant import vehicle as veh
from plant.battery import BatteryModel, BatteryState
from plant.maps import LossMap, MapSlice
from plant.params import Driveline, Params
from plant.split import Strategy

_BISECTIONS = 30


class Allocation(NamedTuple):
    front_nm: float  # shaft torque of each front motor (FL = FR)
    rear_nm: float  # shaft torque of each rear motor (RL = RR)
    gamma: float  # front share of the traction torque actually applied
    limited: bool  # a motor or battery limit cut the demand


def applied(front_nm: float, rear_nm: float, gamma: float, demand_wheel_nm: float, driveline: Driveline) -> Allocation:
    """Setpoints that came from elsewhere (a firmware VCU) as an `Allocation`; limited when short of the demand."""
    wheel = 2.0 * (driveline.wheel_torque_nm(front_nm) + driveline.wheel_torque_nm(rear_nm))
    return Allocation(front_nm, rear_nm, gamma, abs(wheel - demand_wheel_nm) > 0.01 * abs(demand_wheel_nm) + 1.0)


class Controller(Protocol):
    """What the closed loop needs from a VCU: one allocation per 10 ms step."""

    name: str

    def step(self, demand_wheel_nm: float, live: MapSlice, battery: BatteryState) -> Allocation: ...

    def idle(self, battery: BatteryState) -> None:
        """A step at rest with no demand (the offline loop skips the physics)."""


class FloatController:
    """float64 reference: the exact gamma_opt search and the loss map's power."""

    name = "float"

    def __init__(self, params: Params, lm: LossMap, strategy: Strategy, idle_paper: bool, aux_w: float) -> None:
        self.p = params
        self.lm = lm
        self.strategy = strategy
        self.idle_paper = idle_paper
        self.aux_w = aux_w
        self.battery = BatteryModel(params.battery)
        self.gear = params.driveline.gear_ratio
        self.eta_g = params.driveline.gear_efficiency
        self.max_speed_rpm = params.motor.max_speed_rpm
        # For skipping the battery checks when they cannot bind: the largest loss of one
        # motor anywhere on the map, and the pack's smallest limits over its SOC range.
        self.max_motor_loss_w = float(np.max(lm.p_cu_w + lm.p_fe_w))
        # (over the SOC window where the BMS does not derate; inside its bands the check always runs)
        b = params.battery
        self.discharge_full_above = b.soc_floor + b.soc_derate_band
        self.charge_full_below = b.soc_ceiling - b.soc_derate_band
        socs = np.linspace(self.discharge_full_above, 1.0, 1001)
        self.min_discharge_limit_w = min(self.battery.discharge_limit_w(float(x)) for x in socs)
        socs = np.linspace(0.0, self.charge_full_below, 1001)
        self.min_charge_limit_w = min(self.battery.charge_limit_w(float(x)) for x in socs)

    def _power_w(self, live: MapSlice, front_nm: float, rear_nm: float) -> float:
        p = live.dc_power_w_scalar
        return 2.0 * (p(front_nm, self.idle_paper) + p(rear_nm, self.idle_paper)) + self.aux_w

    def _scale_to_power(
        self, live: MapSlice, front: float, rear: float, ok: Callable[[float], bool]
    ) -> tuple[float, float]:
        """Largest common factor k in [0, 1] with ok(power(k*front, k*rear))."""
        lo, hi = 0.0, 1.0
        for _ in range(_BISECTIONS):
            mid = 0.5 * (lo + hi)
            if ok(self._power_w(live, mid * front, mid * rear)):
                lo = mid
            else:
                hi = mid
        return lo * front, lo * rear

    def idle(self, battery: BatteryState) -> None:
        return None

    def step(self, demand_wheel_nm: float, live: MapSlice, battery: BatteryState) -> Allocation:
        soc = battery.soc
        if demand_wheel_nm > 0.0:
            return self._traction(demand_wheel_nm, live, soc)
        if demand_wheel_nm < 0.0 and live.speed_rpm > 0.0:
            return self._braking(demand_wheel_nm, live, soc)
        return Allocation(0.0, 0.0, 0.5, False)

    def _traction(self, demand_wheel_nm: float, live: MapSlice, soc: float) -> Allocation:
        # above the map's top speed the inverter gives no traction torque (overspeed cut-off)
        limit = live.motoring_limit_nm if live.speed_rpm < self.max_speed_rpm else 0.0
        demand = demand_wheel_nm / (self.gear * self.eta_g)  # summed over four shafts
        limited = demand > 4.0 * limit
        demand = min(demand, 4.0 * limit)
        gamma = self.strategy.gamma(self.lm, live, demand)
        rear = min((1.0 - gamma) * demand * 0.5, limit)  # honour the rear limit (V_norm maps)
        front = demand * 0.5 - rear
        omega = live.speed_rpm * (math.pi / 30.0)
        # an upper bound of the DC power: every motor at the map's largest loss
        bound = (demand * omega + 4.0 * self.max_motor_loss_w) / live.inverter_efficiency + self.aux_w
        if bound > self.min_discharge_limit_w or soc < self.discharge_full_above:
            p_max = self.battery.discharge_limit_w(soc)
            if self._power_w(live, front, rear) > p_max:
                front, rear = self._scale_to_power(live, front, rear, lambda p: p <= p_max)
                limited = True
        total = front + rear
        return Allocation(front, rear, front / total if total > 0 else 0.5, limited)

    def _braking(self, demand_wheel_nm: float, live: MapSlice, soc: float) -> Allocation:
        decel = -demand_wheel_nm / (self.p.vehicle.wheel_radius_m * self.p.vehicle.mass_kg)
        share = veh.ideal_front_brake_share(self.p.vehicle, decel)
        to_shaft = self.eta_g / self.gear
        cap = live.generating_limit_nm
        front = max(share * demand_wheel_nm * 0.5 * to_shaft, -cap)
        rear = max((1.0 - share) * demand_wheel_nm * 0.5 * to_shaft, -cap)
        limited = front == -cap or rear == -cap
        # regeneration returns at most the shaft power (losses only reduce it)
        lowest = 2.0 * (front + rear) * live.speed_rpm * (math.pi / 30.0) + self.aux_w
        if lowest < -self.min_charge_limit_w or soc > self.charge_full_below:
            p_min = -self.battery.charge_limit_w(soc)
            if self._power_w(live, front, rear) < p_min:
                front, rear = self._scale_to_power(live, front, rear, lambda p: p >= p_min)
                limited = True
        return Allocation(front, rear, share, limited)
