"""Torque allocation of one step (pure): demand -> per-motor shaft torques, 0.01 Nm.

The fixed-point twin of `plant.allocation.FloatController`, with the battery's
power limits taken from BMS_LIMITS through a calibrated efficiency instead of
the loss map.  Front motors (FL = FR) get `front`, rear motors `rear`; n is
the calibration's `motors_per_axle` (1 or 2), so that n * (front + rear) is
the total shaft torque.
"""

from __future__ import annotations

from typing import NamedTuple

from firmware_model.calib import Calibration
from firmware_model.cint import div, i32, mul, shr
from firmware_model.config import MIN_POWER_SPEED_RAW, Q14_ONE


class Split(NamedTuple):
    front: int
    rear: int


def _power_torque(power_w: int, k: int, speed_raw: int) -> int:
    """Total shaft torque (0.01 Nm) at which the motors reach `power_w` at `speed_raw`."""
    return div(mul(power_w, k), speed_raw)


def _scale(split_front: int, split_rear: int, total_max: int, n: int) -> tuple[int, int]:
    """Scale front and rear by total_max / (n front + n rear), |total_max| below that sum."""
    total = i32(n * (split_front + split_rear))
    return div(mul(split_front, total_max), total), div(mul(split_rear, total_max), total)


def traction(cal: Calibration, demand_raw: int, gamma: int, motoring: int, discharge_raw: int, speed_raw: int) -> Split:
    """Eq. 21: front = gamma * T / n per motor, rear = (1 - gamma) * T / n, within the limits."""
    n = cal.motors_per_axle
    demand = div(mul(demand_raw, cal.drive_to_shaft_q14), Q14_ONE)  # total shaft torque
    if demand > 2 * n * motoring:
        demand = 2 * n * motoring
    rear = div(mul(demand, 200 - gamma), 200 * n)
    if rear > motoring:
        rear = motoring
    front = div(demand, n) - rear
    available_w = mul(discharge_raw, cal.power_lsb_w) - cal.aux_power_w
    if available_w <= 0:  # the BMS gives nothing beyond the auxiliary load: no traction, at any speed
        if front + rear > 0:
            front, rear = 0, 0
    elif speed_raw >= MIN_POWER_SPEED_RAW:  # below it the power cap is not computed (torque x speed ~ 0)
        cap = _power_torque(available_w, cal.motoring_power_k, speed_raw)
        if i32(n * (front + rear)) > cap:
            front, rear = _scale(front, rear, cap, n)
    return Split(front, rear)


def brake_share_q14(cal: Calibration, demand_raw: int) -> int:
    """Ideal braking distribution: the front axle's share under the demanded deceleration."""
    share = cal.brake_share_static_q14 + shr(mul(-demand_raw, cal.brake_share_slope_q28), 14)
    return Q14_ONE if share > Q14_ONE else share


def braking(cal: Calibration, demand_raw: int, generating: int, charge_raw: int, speed_raw: int) -> Split:
    """Regenerative torque (negative) by the ideal distribution, within the motors' and the battery's limits."""
    n = cal.motors_per_axle
    demand = div(mul(demand_raw, cal.brake_to_shaft_q14), Q14_ONE)  # total shaft torque, < 0
    front = div(mul(demand, brake_share_q14(cal, demand_raw)), n * Q14_ONE)
    rear = div(demand, n) - front
    if front < -generating:
        front = -generating
    if rear < -generating:
        rear = -generating
    if speed_raw >= MIN_POWER_SPEED_RAW:
        accepted_w = i32(mul(charge_raw, cal.power_lsb_w) + cal.aux_power_w)  # the auxiliary load takes its share
        cap = _power_torque(accepted_w, cal.generating_power_k, speed_raw)
        if i32(-n * (front + rear)) > cap:
            front, rear = _scale(front, rear, -cap, n)
    return Split(front, rear)
