"""Internal-resistance battery (Eq. 25) with Coulomb counting (Eq. 26)."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from plant.jit import kernel
from plant.params import Battery


class BatteryLimitError(ValueError):
    """The power asked for is more than the pack can deliver at any current."""


class BatteryState(NamedTuple):
    soc: float
    v_dc: float  # terminal voltage = DC-link voltage (no cable drop, Section 5)
    current_a: float  # positive when discharging


class Pack(NamedTuple):
    """The pack as the kernels take it: OCV table (Eq. 25's V_oc over SOC), R_i, Q_0 (Eq. 26), limits."""

    ocv_soc: np.ndarray
    ocv_v: np.ndarray
    r_ohm: float
    capacity_as: float
    min_voltage_v: float
    max_voltage_v: float
    max_discharge_current_a: float
    max_charge_current_a: float
    soc_floor: float
    soc_ceiling: float
    soc_derate_band: float


def pack_of(b: Battery) -> Pack:
    return Pack(
        np.array(b.ocv_soc, dtype=np.float64), np.array(b.ocv_v, dtype=np.float64), b.internal_resistance_ohm,
        b.capacity_as, b.min_voltage_v, b.max_voltage_v, b.max_discharge_current_a, b.max_charge_current_a,
        b.soc_floor, b.soc_ceiling, b.soc_derate_band,
    )  # fmt: skip


@kernel
def ocv_v(pack: Pack, soc: float) -> float:
    """Piecewise-linear OCV table, held flat outside 0..1."""
    xs, ys = pack.ocv_soc, pack.ocv_v
    if soc <= xs[0]:
        return ys[0]
    if soc >= xs[-1]:
        return ys[-1]
    i = np.searchsorted(xs, soc, side="right") - 1
    return ys[i] + (ys[i + 1] - ys[i]) * (soc - xs[i]) / (xs[i + 1] - xs[i])


@kernel
def current_for_power_a(r_ohm: float, ocv_v: float, power_w: float) -> float:
    """Eq. 25: solve P = (V_oc - I R) I for the smaller root I; NaN when no current gives `power_w`."""
    disc = ocv_v * ocv_v - 4.0 * r_ohm * power_w
    if disc < 0.0:
        return math.nan
    # (V - sqrt(disc)) / 2R written without cancellation for small powers
    return 2.0 * power_w / (ocv_v + math.sqrt(disc))


def limit_error(r_ohm: float, ocv_v: float, power_w: float) -> BatteryLimitError:
    return BatteryLimitError(f"{power_w / 1e3:.1f} kW exceeds the pack's maximum {ocv_v**2 / (4e3 * r_ohm):.1f} kW")


@kernel
def step(pack: Pack, soc: float, power_w: float, dt_s: float) -> tuple[float, float, float]:
    """(SOC, terminal voltage, current) after drawing `power_w` at the terminals for `dt_s` (negative charges);
    the current is NaN when the pack cannot give that power."""
    ocv = ocv_v(pack, soc)
    i = current_for_power_a(pack.r_ohm, ocv, power_w)
    soc_next = soc - i * dt_s / pack.capacity_as  # Eq. 26, discharge positive
    # the plant stops drawing from an empty pack (and charging a full one), so this clamp only takes the
    # last step's overshoot, at most one 10 ms step of the auxiliary load (~1e-7 of the capacity)
    return min(max(soc_next, 0.0), 1.0), ocv - i * pack.r_ohm, i


@kernel
def discharge_derate(pack: Pack, soc: float) -> float:
    """The BMS's discharge factor: 1 above the floor's band, falling linearly to 0 at the SOC floor."""
    return min(max((soc - pack.soc_floor) / pack.soc_derate_band, 0.0), 1.0)


@kernel
def charge_derate(pack: Pack, soc: float) -> float:
    """The BMS's charge factor: 1 below the ceiling's band, falling linearly to 0 at the SOC ceiling."""
    return min(max((pack.soc_ceiling - soc) / pack.soc_derate_band, 0.0), 1.0)


@kernel
def discharge_current_limit_a(pack: Pack, soc: float) -> float:
    """Largest discharge current (>= 0) within the current limit and the minimum voltage, derated near the SOC
    floor."""
    i = min(pack.max_discharge_current_a, (ocv_v(pack, soc) - pack.min_voltage_v) / pack.r_ohm)
    return max(i, 0.0) * discharge_derate(pack, soc)


@kernel
def charge_current_limit_a(pack: Pack, soc: float) -> float:
    """Largest charging current (>= 0) within the current limit and the maximum voltage, derated near the SOC
    ceiling."""
    i = min(pack.max_charge_current_a, (pack.max_voltage_v - ocv_v(pack, soc)) / pack.r_ohm)
    return max(i, 0.0) * charge_derate(pack, soc)


@kernel
def discharge_limit_w(pack: Pack, soc: float) -> float:
    """Terminal power at the discharge current limit."""
    i = discharge_current_limit_a(pack, soc)
    return i * (ocv_v(pack, soc) - i * pack.r_ohm)


@kernel
def charge_limit_w(pack: Pack, soc: float) -> float:
    """Charging power (>= 0) at the charge current limit."""
    i = charge_current_limit_a(pack, soc)
    return i * (ocv_v(pack, soc) + i * pack.r_ohm)


class BatteryModel:
    def __init__(self, params: Battery) -> None:
        self.p = params
        self.pack = pack_of(params)
        self.r_ohm = params.internal_resistance_ohm

    def ocv_v(self, soc: float) -> float:
        """Piecewise-linear OCV table, held flat outside 0..1."""
        return ocv_v(self.pack, soc)

    def current_for_power(self, ocv_v: float, power_w: float) -> float:
        """Eq. 25: solve P = (V_oc - I R) I for the smaller root I."""
        i = current_for_power_a(self.r_ohm, ocv_v, power_w)
        if math.isnan(i):
            raise limit_error(self.r_ohm, ocv_v, power_w)
        return i

    def initial(self, soc: float, power_w: float = 0.0) -> BatteryState:
        ocv = self.ocv_v(soc)
        i = self.current_for_power(ocv, power_w)
        return BatteryState(soc, ocv - i * self.r_ohm, i)

    def step(self, state: BatteryState, power_w: float, dt_s: float) -> BatteryState:
        """Draw `power_w` at the terminals for `dt_s` (negative charges)."""
        after = BatteryState(*step(self.pack, state.soc, power_w, dt_s))
        if math.isnan(after.current_a):
            raise limit_error(self.r_ohm, self.ocv_v(state.soc), power_w)
        return after

    def discharge_derate(self, soc: float) -> float:
        return discharge_derate(self.pack, soc)

    def charge_derate(self, soc: float) -> float:
        return charge_derate(self.pack, soc)

    def discharge_current_limit_a(self, soc: float) -> float:
        return discharge_current_limit_a(self.pack, soc)

    def charge_current_limit_a(self, soc: float) -> float:
        return charge_current_limit_a(self.pack, soc)

    def discharge_limit_w(self, soc: float) -> float:
        return discharge_limit_w(self.pack, soc)

    def charge_limit_w(self, soc: float) -> float:
        return charge_limit_w(self.pack, soc)
