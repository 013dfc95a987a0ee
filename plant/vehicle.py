"""Longitudinal vehicle dynamics (Eq. 1-7)."""

from __future__ import annotations

import math
from typing import NamedTuple

from plant.jit import kernel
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
    return front_brake_share(v.front_static_fraction, v.cg_height_m / v.wheelbase_m, decel_ms2)


@kernel
def front_brake_share(front_static_fraction: float, cg_height_per_wheelbase: float, decel_ms2: float) -> float:
    """`ideal_front_brake_share` on floats (the kernels' form)."""
    z = max(decel_ms2, 0.0) / G_MS2
    share = front_static_fraction + cg_height_per_wheelbase * z
    return min(max(share, 0.0), 1.0)


class LevelRoad(NamedTuple):
    """Eq. 1-5 on a level road with the constants folded: the 10 ms loop's fast path (`level_road`).

    Equal to `road_load_n` and `acceleration_ms2` at zero grade (test).
    """

    mass_kg: float
    aero_k: float  # Eq. 3's 1/2 rho C_d A
    roll_n: float  # Eq. 4 at zero grade

    def aero_n(self, speed_ms: float) -> float:
        return level_aero_n(self, speed_ms)

    def road_load_n(self, speed_ms: float) -> float:
        return level_road_load_n(self, speed_ms)

    def acceleration_ms2(self, tractive_force_n: float, speed_ms: float) -> float:
        return level_acceleration_ms2(self, tractive_force_n, speed_ms)


def level_road(v: Vehicle) -> LevelRoad:
    return LevelRoad(v.mass_kg, 0.5 * v.air_density_kgm3 * v.drag_coefficient * v.frontal_area_m2, rolling_n(v))


@kernel
def level_aero_n(road: LevelRoad, speed_ms: float) -> float:
    return road.aero_k * speed_ms * speed_ms


@kernel
def level_road_load_n(road: LevelRoad, speed_ms: float) -> float:
    return road.aero_k * speed_ms * speed_ms + road.roll_n


@kernel
def level_acceleration_ms2(road: LevelRoad, tractive_force_n: float, speed_ms: float) -> float:
    net = tractive_force_n - road.aero_k * speed_ms * speed_ms
    if speed_ms > 0.0:
        return (net - road.roll_n) / road.mass_kg
    if abs(net) <= road.roll_n:
        return 0.0
    return (net - math.copysign(road.roll_n, net)) / road.mass_kg
