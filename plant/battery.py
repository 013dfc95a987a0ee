"""Internal-resistance battery (Eq. 25) with Coulomb counting (Eq. 26)."""

from __future__ import annotations

import bisect
import math
from typing import NamedTuple

from plant.params import Battery


class BatteryLimitError(ValueError):
    """The power asked for is more than the pack can deliver at any current."""


class BatteryState(NamedTuple):
    soc: float
    v_dc: float  # terminal voltage = DC-link voltage (no cable drop, Section 5)
    current_a: float  # positive when discharging


class BatteryModel:
    def __init__(self, params: Battery) -> None:
        self.p = params
        self.capacity_as = params.capacity_as
        self.r_ohm = params.internal_resistance_ohm

    def ocv_v(self, soc: float) -> float:
        """Piecewise-linear OCV table, held flat outside 0..1."""
        xs, ys = self.p.ocv_soc, self.p.ocv_v
        if soc <= xs[0]:
            return ys[0]
        if soc >= xs[-1]:
            return ys[-1]
        i = bisect.bisect_right(xs, soc) - 1
        return ys[i] + (ys[i + 1] - ys[i]) * (soc - xs[i]) / (xs[i + 1] - xs[i])

    def current_for_power(self, ocv_v: float, power_w: float) -> float:
        """Eq. 25: solve P = (V_oc - I R) I for the smaller root I."""
        r = self.r_ohm
        disc = ocv_v * ocv_v - 4.0 * r * power_w
        if disc < 0.0:
            raise BatteryLimitError(f"{power_w / 1e3:.1f} kW exceeds the pack's maximum {ocv_v**2 / (4e3 * r):.1f} kW")
        # (V - sqrt(disc)) / 2R written without cancellation for small powers
        return 2.0 * power_w / (ocv_v + math.sqrt(disc))

    def initial(self, soc: float, power_w: float = 0.0) -> BatteryState:
        ocv = self.ocv_v(soc)
        i = self.current_for_power(ocv, power_w)
        return BatteryState(soc, ocv - i * self.p.internal_resistance_ohm, i)

    def step(self, state: BatteryState, power_w: float, dt_s: float) -> BatteryState:
        """Draw `power_w` at the terminals for `dt_s` (negative charges)."""
        ocv = self.ocv_v(state.soc)
        i = self.current_for_power(ocv, power_w)
        soc = state.soc - i * dt_s / self.capacity_as  # Eq. 26, discharge positive
        # the plant stops drawing from an empty pack (and charging a full one), so this clamp only takes the
        # last step's overshoot, at most one 10 ms step of the auxiliary load (~1e-7 of the capacity)
        return BatteryState(min(max(soc, 0.0), 1.0), ocv - i * self.r_ohm, i)

    def discharge_derate(self, soc: float) -> float:
        """The BMS's discharge factor: 1 above the floor's band, falling linearly to 0 at the SOC floor."""
        p = self.p
        return min(max((soc - p.soc_floor) / p.soc_derate_band, 0.0), 1.0)

    def charge_derate(self, soc: float) -> float:
        """The BMS's charge factor: 1 below the ceiling's band, falling linearly to 0 at the SOC ceiling."""
        p = self.p
        return min(max((p.soc_ceiling - soc) / p.soc_derate_band, 0.0), 1.0)

    def discharge_current_limit_a(self, soc: float) -> float:
        """Largest discharge current (>= 0) within the current limit and the minimum voltage, derated near the
        SOC floor."""
        i = min(self.p.max_discharge_current_a, (self.ocv_v(soc) - self.p.min_voltage_v) / self.r_ohm)
        return max(i, 0.0) * self.discharge_derate(soc)

    def charge_current_limit_a(self, soc: float) -> float:
        """Largest charging current (>= 0) within the current limit and the maximum voltage, derated near the
        SOC ceiling."""
        i = min(self.p.max_charge_current_a, (self.p.max_voltage_v - self.ocv_v(soc)) / self.r_ohm)
        return max(i, 0.0) * self.charge_derate(soc)

    def discharge_limit_w(self, soc: float) -> float:
        """Terminal power at the discharge current limit."""
        i = self.discharge_current_limit_a(soc)
        return i * (self.ocv_v(soc) - i * self.r_ohm)

    def charge_limit_w(self, soc: float) -> float:
        """Charging power (>= 0) at the charge current limit."""
        i = self.charge_current_limit_a(soc)
        return i * (self.ocv_v(soc) + i * self.r_ohm)
