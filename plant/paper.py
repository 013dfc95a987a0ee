"""Figures quoted from the paper, for side-by-side reports (never used in the physics)."""

from __future__ import annotations

# Table 6 (Manhattan Bus Cycle, SOC 20 %, V_dclink,start 82 V): J [kJ], km/kWh, benefit [%]
TABLE6 = {
    "uniform": (2609.60, 4.58, None),
    "vnorm": (2477.60, 4.83, 5.3),
    "vdclink": (2380.60, 4.86, 6.0),
}
TABLE6_DISTANCE_KM = 3.32  # the cycle's length, Section 5


def implied_energy_kj(km_per_kwh: float, distance_km: float = TABLE6_DISTANCE_KM) -> float:
    """The J that a km/kWh figure implies over the cycle's distance."""
    return distance_km / km_per_kwh * 3600.0
