"""Propulsion sizing of Section 2.2: Table 3 (vehicle) and Table 4 (per unit).

Margins as the paper states them: +2 km/h on the maximum speed and +1 % on
every gradient (Section 2.2).  Gradeability powers are taken at the stated
speeds (5 and 25 km/h), which is what reproduces the paper's 12.5 and 33.5 kW.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from plant import vehicle as veh
from plant.params import G_MS2, Params

SPEED_MARGIN_KMH = 2.0
GRADE_MARGIN_PCT = 1.0
PEAK_OVER_CONTINUOUS = 1.8  # water cooling, Section 2.2


@dataclass(frozen=True)
class Row:
    requirement: str
    allocation: str  # C continuous or P peak
    quantity: str
    unit: str
    paper: float
    model: float
    note: str = ""


def _force_n(
    p: Params, speed_kmh: float, grade_pct: float, accel_ms2: float = 0.0, mass_kg: float | None = None
) -> float:
    theta = math.atan(grade_pct / 100.0)
    v = p.vehicle
    m = mass_kg or v.mass_kg
    return m * accel_ms2 + veh.aero_n(v, speed_kmh / 3.6) + veh.rolling_n(v, theta, m) + veh.grade_n(v, theta, m)


def table3(p: Params) -> list[Row]:
    r = p.vehicle.wheel_radius_m
    v_max = 45.0 + SPEED_MARGIN_KMH
    f_max = _force_n(p, v_max, 0.0)
    rows = [
        Row("max speed 45 km/h", "C", "power", "kW", 7.2, f_max * v_max / 3.6 / 1e3),
        Row("max speed 45 km/h", "C", "torque", "Nm", 183, f_max * r),
        Row("max speed 45 km/h", "C", "speed", "rpm", 377, v_max / 3.6 / r * 30 / math.pi),
        Row("take-off 28 %", "P", "torque", "Nm", 3275, _force_n(p, 0.0, 28 + GRADE_MARGIN_PCT) * r),
    ]
    for grade, speed, paper_kw, paper_nm in ((25, 5.0, 12.5, 2971), (12, 25.0, 33.5, 1598)):
        f = _force_n(p, speed, grade + GRADE_MARGIN_PCT)
        rows.append(Row(f"{grade} % at {speed:.0f} km/h", "C", "power", "kW", paper_kw, f * speed / 3.6 / 1e3))
        rows.append(Row(f"{grade} % at {speed:.0f} km/h", "C", "torque", "Nm", paper_nm, f * r))
    gross = _force_n(p, 0.0, 0.0, 3.0) * r
    curb = _force_n(p, 0.0, 0.0, 3.0, p.vehicle.curb_mass_kg) * p.vehicle.tyre_free_radius_m
    note = f"paper's 2533 matches curb mass and free radius: {curb:.0f} Nm"
    rows.append(Row("peak acceleration 3 m/s^2", "P", "torque", "Nm", 2533, gross, note))
    rows.append(Row("peak deceleration 3 m/s^2", "P", "torque", "Nm", 2533, gross, note))
    return rows


def table4(p: Params) -> list[Row]:
    rows3 = table3(p)
    cont = [row for row in rows3 if row.allocation == "C"]
    t_cont = max(row.model for row in cont if row.quantity == "torque")  # Eq. 9
    p_cont = max(row.model for row in cont if row.quantity == "power")
    base_rpm = p_cont * 1e3 / t_cont * 30 / math.pi  # Eq. 7
    max_rpm = next(row.model for row in rows3 if row.quantity == "speed")
    units = p.driveline.motors  # Table 4 is per motor (the paper's four)
    return [
        Row("peak", "P", "torque", "Nm", 1337, PEAK_OVER_CONTINUOUS * t_cont / units),
        Row("peak", "P", "power", "kW", 15.1, PEAK_OVER_CONTINUOUS * p_cont / units),
        Row("continuous", "C", "torque", "Nm", 743, t_cont / units),
        Row("continuous", "C", "power", "kW", 8.4, p_cont / units),
        Row("speed", "", "maximum", "rpm", 377, max_rpm),
        Row("speed", "", "base", "rpm", 108, base_rpm),
    ]


def driveline_lines(p: Params) -> list[str]:
    v, d = p.vehicle, p.driveline
    rpm_2000_kmh = 2000 / d.gear_ratio * math.pi / 30 * v.wheel_radius_m * 3.6
    return [
        f"tyre: free radius {v.tyre_free_radius_m:.4f} m, rolling radius "
        f"{v.wheel_radius_m:.4f} m ({v.rolling_radius_factor:.0%} of free)",
        f"gear ratio {d.gear_ratio:.2f} (125 Nm x {d.gear_ratio:.2f} x {d.gear_efficiency:.2f} = "
        f"{125.0 * d.gear_ratio * d.gear_efficiency:.0f} Nm, Table 4: 1337); motor 2000 rpm = {rpm_2000_kmh:.1f} km/h "
        "(paper: approx. 23)",
        f"g = {G_MS2} m/s^2",
    ]
