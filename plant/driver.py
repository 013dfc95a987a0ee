"""Virtual driver: a speed follower that asks for total wheel torque T_d (Fig. 9)."""

from __future__ import annotations

from plant import vehicle as veh
from plant.params import Vehicle

KP_PER_S = 2.0  # proportional gain on the speed error, (m/s^2)/(m/s)
KI_PER_S2 = 1.0  # integral gain
INTEGRAL_LIMIT_M = 1.0  # anti-windup bound on the integrated error, m
STANDSTILL_MS = 0.01


class SpeedFollower:
    """Feed-forward of the reference acceleration and the road load, plus PI."""

    def __init__(self, vehicle: Vehicle, dt_s: float) -> None:
        self.road = veh.LevelRoad(vehicle)
        self.mass_kg = vehicle.mass_kg
        self.radius_m = vehicle.wheel_radius_m
        self.dt_s = dt_s
        self.integral_m = 0.0

    def torque_demand_nm(self, v_ref_ms: float, v_ref_next_ms: float, speed_ms: float) -> float:
        if v_ref_ms == 0.0 and v_ref_next_ms == 0.0 and speed_ms < STANDSTILL_MS:
            self.integral_m = 0.0
            return 0.0  # stopped: the service brake holds, no torque asked
        error = v_ref_ms - speed_ms
        self.integral_m = min(max(self.integral_m + error * self.dt_s, -INTEGRAL_LIMIT_M), INTEGRAL_LIMIT_M)
        accel = (v_ref_next_ms - v_ref_ms) / self.dt_s + KP_PER_S * error + KI_PER_S2 * self.integral_m
        force = self.mass_kg * accel + self.road.road_load_n(speed_ms)
        return force * self.radius_m  # Eq. 6
