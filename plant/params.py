"""Every vehicle, driveline, motor and battery parameter, in one place.

Values from the paper (Table 1, Table 5, Section 5) are marked with their source;
the rest are assumptions, each with its reason.  Nothing else in the project
repeats these numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from plant.jit import kernel

G_MS2 = 9.81  # gravitational acceleration, m/s^2
DT_S = 0.01  # control and simulation step, 10 ms (Section 4.1, Eq. 19)


def tyre_free_radius_m(width_mm: float, aspect_pct: float, rim_in: float) -> float:
    """Unloaded radius of an ISO tyre size such as 225/50 R18."""
    return (rim_in * 25.4 / 2.0 + width_mm * aspect_pct / 100.0) / 1000.0


@dataclass(frozen=True)
class Vehicle:
    """Longitudinal vehicle (Table 1; Eq. 1-7)."""

    mass_kg: float = 3500.0  # gross vehicle weight, Table 1
    curb_mass_kg: float = 2400.0  # Table 1
    frontal_area_m2: float = 4.73  # Table 1
    drag_coefficient: float = 0.4  # Table 1
    rolling_coefficient: float = 0.01  # Section 2.2, Eq. 4
    air_density_kgm3: float = 1.293  # Section 2.2, Eq. 3
    # 225/50 R18 has a free radius of 0.3411 m.  Table 3 gives 377 wheel rpm at
    # 47 km/h (45 km/h + 2 km/h margin), i.e. 0.331 m: the dynamic rolling radius
    # of a loaded tyre is about 97 % of the free radius, which we adopt.
    tyre_free_radius_m: float = tyre_free_radius_m(225, 50, 18)
    rolling_radius_factor: float = 0.97
    # Not in the paper (assumed): wheelbase and centre-of-gravity height of a
    # 4.94 m low-floor shuttle with the pack under the floor; static 50/50 axle
    # load (four identical in-wheel motors, pack centred).
    wheelbase_m: float = 3.30
    cg_height_m: float = 0.80
    front_static_fraction: float = 0.50

    @property
    def wheel_radius_m(self) -> float:
        return self.tyre_free_radius_m * self.rolling_radius_factor


@dataclass(frozen=True)
class Driveline:
    """Inverter and reduction gear per wheel (Section 5: 95 % each)."""

    inverter_efficiency: float = 0.95
    gear_efficiency: float = 0.95
    # Ratio so that the rated 125 Nm motor gives the unit peak wheel torque of
    # Table 4 (1337 Nm) through the 95 % gear: 1337 / (125 * 0.95) = 11.26.
    unit_peak_wheel_torque_nm: float = 1337.0  # Table 4
    rated_motor_torque_nm: float = 125.0  # Table 5
    aux_power_w: float = 400.0  # 12 V DC-DC load, Section 5

    @property
    def gear_ratio(self) -> float:
        return self.unit_peak_wheel_torque_nm / (self.rated_motor_torque_nm * self.gear_efficiency)

    def wheel_torque_nm(self, shaft_nm: float) -> float:
        """Gear (Eq. 6 at the wheel): the loss is on the motor side when driving, on the wheel side braking."""
        return wheel_torque_nm(self.gear_ratio, self.gear_efficiency, shaft_nm)


@kernel
def wheel_torque_nm(gear_ratio: float, gear_efficiency: float, shaft_nm: float) -> float:
    """`Driveline.wheel_torque_nm` on floats (the kernels' form)."""
    return shaft_nm * gear_ratio * (gear_efficiency if shaft_nm >= 0.0 else 1.0 / gear_efficiency)


@dataclass(frozen=True)
class Motor:
    """IPMSM dq model of Eq. 10-16 (Table 5: 3 phases, 12 poles, 125 Nm rated).

    psi_a, Ld, Lq, Ra, Rc and the current limit come from the fit in
    `plant.motor_fit` (run `shuttle-hil fit-motor` for its report).  Currents and
    voltages are amplitude-invariant dq peak values; the phase-peak voltage limit
    is 0.95 * V_dc / sqrt(3) (Eq. 13 with eta_inv = 0.95, space-vector PWM).
    """

    pole_pairs: int = 6  # 12 poles, Table 5; Eq. 10's 3/4*N_p = 3/2*pole pairs
    psi_a_wb: float = 0.0618
    ld_h: float = 0.227e-3
    lq_h: float = 0.340e-3
    ra_ohm: float = 0.015
    rc_ohm: float = 30.0
    current_limit_a: float = 214.6
    voltage_utilisation: float = 0.95  # eta_inv of Eq. 13
    # Map range: above the 4245 rpm of 47 km/h; at 4400 rpm the motor still holds
    # 0 Nm with flux-weakening current down to 66 V.
    max_speed_rpm: float = 4400.0

    def voltage_limit_v(self, v_dc: float) -> float:
        return self.voltage_utilisation * v_dc / math.sqrt(3.0)


# Open-circuit voltage of the pack over SOC (Table 1: 73-108 V).  A generic
# Li-ion shape: steep at both ends, 90 V (the paper's V_norm) near 55 % SOC, and
# 82 V at 20 % SOC so that the DC link starts at the paper's 82 V (Section 5).
OCV_SOC = (0.0, 0.05, 0.10, 0.20, 0.30, 0.40, 0.50, 0.60, 0.70, 0.80, 0.90, 1.00)
OCV_V = (73.0, 77.0, 79.5, 82.05, 84.3, 86.6, 88.9, 91.2, 94.0, 97.4, 101.8, 108.0)


@dataclass(frozen=True)
class Battery:
    """Internal-resistance pack (Eq. 25-26)."""

    energy_kwh: float = 15.0  # Table 1
    internal_resistance_ohm: float = 0.010  # assumed; see README (10 vs 20 mOhm)
    ocv_soc: tuple[float, ...] = OCV_SOC
    ocv_v: tuple[float, ...] = OCV_V
    # Pack limits (assumed, typical of a 1-3C traction pack).
    min_voltage_v: float = 70.0
    max_voltage_v: float = 112.0
    max_discharge_current_a: float = 800.0  # ~4.3C peak
    max_charge_current_a: float = 500.0  # ~2.7C regen peak
    # The BMS's SOC window (assumed, typical of an NMC traction pack: a reserve at both ends protects the cells
    # from deep discharge and overcharge): the limits fall linearly to zero over the last `soc_derate_band`
    # before the floor and the ceiling.  Table 6's run (20 % -> 12.8 %) never reaches the band.
    soc_floor: float = 0.05
    soc_ceiling: float = 0.95
    soc_derate_band: float = 0.05

    @property
    def nominal_voltage_v(self) -> float:
        """Mean OCV over SOC, used to turn kWh into Ah."""
        area = 0.0
        for i in range(len(self.ocv_soc) - 1):
            area += 0.5 * (self.ocv_v[i] + self.ocv_v[i + 1]) * (self.ocv_soc[i + 1] - self.ocv_soc[i])
        return area

    @property
    def capacity_as(self) -> float:
        """Q_0 of Eq. 26 in ampere-seconds."""
        return self.energy_kwh * 3.6e6 / self.nominal_voltage_v


@dataclass(frozen=True)
class Params:
    vehicle: Vehicle = field(default_factory=Vehicle)
    driveline: Driveline = field(default_factory=Driveline)
    motor: Motor = field(default_factory=Motor)
    battery: Battery = field(default_factory=Battery)

    @property
    def motor_rpm_per_ms(self) -> float:
        """Motor speed (rpm) per vehicle speed (m/s): through the wheel's rolling radius and the gear."""
        return self.driveline.gear_ratio * 30.0 / (math.pi * self.vehicle.wheel_radius_m)

    def with_battery_resistance(self, r_ohm: float) -> Params:
        """The same parameters with another pack internal resistance (`--battery-r-mohm`, the sweep's axis)."""
        return replace(self, battery=replace(self.battery, internal_resistance_ohm=r_ohm))


DEFAULT = Params()
