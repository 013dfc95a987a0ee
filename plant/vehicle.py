"""Longitudinal vehicle dynamics (Eq. 1-7)."""

from __future__ import annotations

import math

from plant.params import G_MS2, Vehicle


def aero_n(v: Vehicle, speed_ms: float) -> float:
    """Eq. 3."""
    return 0.5 * v.air_density_kgm3 * v.drag_coefficient * v.frontal_area_m2 * speed_ms * speed_ms


def rolling_n(v: Vehicle, grade_rad: float = 0.0, mass_kg: float | None = None) -> float:
    """Eq. 4."""
    return v.rolling_coefficient * (mass_kg or v.mass_kg) * G_MS2 * math.cos(grade_rad)


def grade_n(v: Vehicle, grade_rad: float = 0.0, mass_kg: float | None = None) -> float:
    """Eq. 5."""
    return (mass_kg or v.mass_kg) * G_MS2 * math.sin(grade_rad)


def road_load_n(v: Vehicle, speed_ms: float, grade_rad: float = 0.0) -> float:
    """Resistance of Eq. 2 when moving forward: aero + rolling + grade."""
    return aero_n(v, speed_ms) + rolling_n(v, grade_rad) + grade_n(v, grade_rad)


def acceleration_ms2(v: Vehicle, tractive_force_n: float, speed_ms: float, grade_rad: float = 0.0) -> float:
    """Eq. 1-2 for a vehicle moving forward, or at rest held by static friction."""
    resist = aero_n(v, speed_ms) + grade_n(v, grade_rad)
    roll = rolling_n(v, grade_rad)
    if speed_ms > 0.0:
        return (tractive_force_n - resist - roll) / v.mass_kg
    net = tractive_force_n - resist
    if abs(net) <= roll:  # static: rolling resistance holds the vehicle
        return 0.0
    return (net - math.copysign(roll, net)) / v.mass_kg


def ideal_front_brake_share(v: Vehicle, decel_ms2: float) -> float:
    """Ideal braking distribution: front share of braking force = front axle load share."""
    z = max(decel_ms2, 0.0) / G_MS2
    share = v.front_static_fraction + v.cg_height_m * z / v.wheelbase_m
    return min(max(share, 0.0), 1.0)


class LevelRoad:
    """Eq. 1-5 on a level road with the constants folded: the 10 ms loop's fast path.

    Equal to `road_load_n` and `acceleration_ms2` at zero grade (test).
    """

    def __init__(self, v: Vehicle) -> None:
        self.mass_kg = v.mass_kg
        self.aero_k = 0.5 * v.air_density_kgm3 * v.drag_coefficient * v.frontal_area_m2
        self.roll_n = rolling_n(v)

    def aero_n(self, speed_ms: float) -> float:
        return self.aero_k * speed_ms * speed_ms

    def road_load_n(self, speed_ms: float) -> float:
        return self.aero_k * speed_ms * speed_ms + self.roll_n

    def acceleration_ms2(self, tractive_force_n: float, speed_ms: float) -> float:
        net = tractive_force_n - self.aero_k * speed_ms * speed_ms
        if speed_ms > 0.0:
            return (net - self.roll_n) / self.mass_kg
        if abs(net) <= self.roll_n:
            return 0.0
        return (net - math.copysign(self.roll_n, net)) / self.mass_kg
