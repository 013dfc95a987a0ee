"""The parameters of a vehicle: its body, driveline, motor, pack, driver and auxiliary load.

The values live in vehicle files (`plant.vehicle_file`; the paper's shuttle is
`plant/data/vehicles/shuttle.toml`, the default): each field here is a key of
its file's section of the same name, with its unit and the rule it must obey
in the field's metadata, from which the schema is printed
(`shuttle-hil vehicle schema`).  Nothing else in the project repeats a vehicle's
numbers.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from typing import Any, NamedTuple

from plant.jit import kernel
from plant.motor_map import MotorTable

G_MS2 = 9.81  # gravitational acceleration, m/s^2
DT_S = 0.01  # control and simulation step, 10 ms (Section 4.1, Eq. 19)


class Rule(NamedTuple):
    """A value's own rule (`vehicle check`): `ok(value)` and how the message says it."""

    text: str
    ok: Callable[[Any], bool]


POSITIVE = Rule("> 0", lambda x: x > 0)
NON_NEGATIVE = Rule(">= 0", lambda x: x >= 0)
EFFICIENCY = Rule("within (0, 1]", lambda x: 0 < x <= 1)
FRACTION = Rule("within [0, 1]", lambda x: 0 <= x <= 1)
OPEN_FRACTION = Rule("within (0, 1)", lambda x: 0 < x < 1)
AT_LEAST_ONE = Rule(">= 1", lambda x: x >= 1)
FILE_NAME = Rule("a file's name or path, relative to the vehicle file", lambda x: bool(x.strip()))
FLAG = Rule("true or false", lambda x: True)
MOTORS_PER_AXLE = Rule("1 or 2", lambda x: x in (1, 2))
DRIVEN_AXLES = ("both", "front", "rear")
AXLES = Rule(", ".join(f'"{a}"' for a in DRIVEN_AXLES), lambda x: x in DRIVEN_AXLES)


def spec(unit: str, rule: Rule, doc: str) -> Any:
    """A parameter: its unit ('' for a plain number), its rule and one line of meaning (the schema's)."""
    return field(metadata={"unit": unit, "rule": rule, "doc": doc})


def tyre_free_radius_m(width_mm: float, aspect_pct: float, rim_in: float) -> float:
    """Unloaded radius of an ISO tyre size such as 225/50 R18."""
    return (rim_in * 25.4 / 2.0 + width_mm * aspect_pct / 100.0) / 1000.0


@dataclass(frozen=True)
class Vehicle:
    """Longitudinal vehicle (Eq. 1-7)."""

    mass_kg: float = spec("kg", POSITIVE, "the mass the runs carry (Eq. 1)")
    curb_mass_kg: float = spec("kg", POSITIVE, "empty mass, at most mass_kg (sizing's curb-mass check)")
    frontal_area_m2: float = spec("m^2", POSITIVE, "A of Eq. 3")
    drag_coefficient: float = spec("", POSITIVE, "C_d of Eq. 3")
    rolling_coefficient: float = spec("", FRACTION, "f_r of Eq. 4")
    air_density_kgm3: float = spec("kg/m^3", POSITIVE, "rho of Eq. 3")
    tyre_free_radius_m: float = spec("m", POSITIVE, "unloaded tyre radius")
    rolling_radius_factor: float = spec("", EFFICIENCY, "dynamic rolling radius over the free radius")
    wheelbase_m: float = spec("m", POSITIVE, "axle distance L (the braking distribution)")
    cg_height_m: float = spec("m", NON_NEGATIVE, "centre-of-gravity height h (load transfer)")
    front_static_fraction: float = spec("", OPEN_FRACTION, "static front-axle share of the weight, l_r / L")

    @property
    def wheel_radius_m(self) -> float:
        return self.tyre_free_radius_m * self.rolling_radius_factor


@dataclass(frozen=True)
class Driveline:
    """The motors' layout, and the inverter and reduction gear of each motor (Eq. 6, 13)."""

    driven_axles: str = spec("", AXLES, "the axles with motors (one axle leaves no front/rear split to choose)")
    motors_per_axle: int = spec("", MOTORS_PER_AXLE, "2: a motor per wheel; 1: one motor per axle, via a differential")
    gear_ratio: float = spec("", POSITIVE, "motor speed over wheel speed")
    gear_efficiency: float = spec("", EFFICIENCY, "the gear's, driving and braking (Eq. 6)")
    inverter_efficiency: float = spec("", EFFICIENCY, "AC power over DC power when motoring (Eq. 21)")

    @property
    def motors(self) -> int:
        return self.motors_per_axle * (2 if self.driven_axles == "both" else 1)

    def wheel_torque_nm(self, shaft_nm: float) -> float:
        """Gear (Eq. 6 at the wheel): the loss is on the motor side when driving, on the wheel side braking."""
        return wheel_torque_nm(self.gear_ratio, self.gear_efficiency, shaft_nm)


@kernel
def wheel_torque_nm(gear_ratio: float, gear_efficiency: float, shaft_nm: float) -> float:
    """`Driveline.wheel_torque_nm` on floats (the kernels' form)."""
    return shaft_nm * gear_ratio * (gear_efficiency if shaft_nm >= 0.0 else 1.0 / gear_efficiency)


@dataclass(frozen=True)
class Motor:
    """IPMSM dq model of Eq. 10-16, one per wheel.

    Currents and voltages are amplitude-invariant dq peak values; the phase-peak
    voltage limit is voltage_utilisation * V_dc / sqrt(3) (Eq. 13, space-vector PWM).
    """

    pole_pairs: int = spec("", AT_LEAST_ONE, "N_p / 2 (Eq. 10)")
    psi_a_wb: float = spec("Wb", POSITIVE, "permanent-magnet flux linkage psi_a (Eq. 10-12)")
    ld_h: float = spec("H", POSITIVE, "d-axis inductance L_d")
    lq_h: float = spec("H", POSITIVE, "q-axis inductance L_q")
    ra_ohm: float = spec("Ohm", POSITIVE, "phase resistance R_a (copper loss, Eq. 15)")
    rc_ohm: float = spec("Ohm", POSITIVE, "iron-loss resistance R_c (Eq. 16)")
    current_limit_a: float = spec("A", POSITIVE, "phase current amplitude limit (Eq. 14)")
    voltage_utilisation: float = spec("", EFFICIENCY, "eta_inv of Eq. 13")
    max_speed_rpm: float = spec("rpm", POSITIVE, "top of the loss map: the motor's top speed")

    def voltage_limit_v(self, v_dc: float) -> float:
        return self.voltage_utilisation * v_dc / math.sqrt(3.0)


@dataclass(frozen=True)
class MappedMotor:
    """A motor given by measured tables (`plant.motor_map`: losses over speed x torque x V_dc, torque envelope)."""

    loss_map_csv: str = spec("", FILE_NAME, "speed_rpm,torque_nm,vdc_v,loss_w (or efficiency), a full grid")
    envelope_csv: str = spec("", FILE_NAME, "speed_rpm,vdc_v,max_motoring_nm,max_generating_nm")
    includes_inverter: bool = spec("", FLAG, "the loss is the drive's, DC side (then inverter_efficiency = 1)")
    max_speed_rpm: float = spec("rpm", POSITIVE, "top of the loss map: the motor's top speed")
    table: MotorTable | None = field(default=None, metadata={"loaded": True})  # the CSVs read (`vehicle_file`)


MOTOR_MODELS: dict[str, type] = {"dq": Motor, "map": MappedMotor}  # [motor] model = "dq" | "map"


@dataclass(frozen=True)
class Battery:
    """Internal-resistance pack (Eq. 25-26) and its BMS window."""

    energy_kwh: float = spec("kWh", POSITIVE, "usable energy (Q_0 of Eq. 26 through the mean OCV)")
    internal_resistance_ohm: float = spec("Ohm", POSITIVE, "R_i of Eq. 25")
    ocv_soc: tuple[float, ...] = spec("", FRACTION, "SOC nodes of the open-circuit voltage, 0 to 1, increasing")
    ocv_v: tuple[float, ...] = spec("V", POSITIVE, "open-circuit voltage at each SOC node, increasing")
    nominal_voltage_v: float = spec("V", POSITIVE, "V_norm: the one voltage of the vnorm strategy's map (Sec. 4.2)")
    min_voltage_v: float = spec("V", POSITIVE, "the BMS's lowest terminal voltage")
    max_voltage_v: float = spec("V", POSITIVE, "the BMS's highest terminal voltage")
    max_discharge_current_a: float = spec("A", POSITIVE, "the BMS's discharge current limit")
    max_charge_current_a: float = spec("A", POSITIVE, "the BMS's charge current limit")
    soc_floor: float = spec("", FRACTION, "no discharge below (the BMS's window)")
    soc_ceiling: float = spec("", FRACTION, "no charge above")
    soc_derate_band: float = spec("", FRACTION, "the limits fall linearly to zero over this band before each end")

    @property
    def mean_ocv_v(self) -> float:
        """Mean OCV over SOC, used to turn kWh into Ah."""
        area = 0.0
        for i in range(len(self.ocv_soc) - 1):
            area += 0.5 * (self.ocv_v[i] + self.ocv_v[i + 1]) * (self.ocv_soc[i + 1] - self.ocv_soc[i])
        return area

    @property
    def capacity_as(self) -> float:
        """Q_0 of Eq. 26 in ampere-seconds."""
        return self.energy_kwh * 3.6e6 / self.mean_ocv_v


@dataclass(frozen=True)
class Driver:
    """The virtual driver's speed follower (Fig. 9): feed-forward plus PI on the speed error."""

    kp_per_s: float = spec("1/s", NON_NEGATIVE, "proportional gain, (m/s^2) per (m/s) of speed error")
    ki_per_s2: float = spec("1/s^2", NON_NEGATIVE, "integral gain, (m/s^2) per m of integrated error")
    integral_limit_m: float = spec("m", NON_NEGATIVE, "anti-windup bound on the integrated error")


@dataclass(frozen=True)
class Auxiliary:
    """The load beside the traction motors."""

    power_w: float = spec("W", NON_NEGATIVE, "constant auxiliary (12 V DC-DC) load on the pack")


@dataclass(frozen=True)
class Params:
    name: str  # the vehicle file's
    vehicle: Vehicle
    driveline: Driveline
    motor: Motor | MappedMotor
    battery: Battery
    driver: Driver
    auxiliary: Auxiliary

    @property
    def motor_rpm_per_ms(self) -> float:
        """Motor speed (rpm) per vehicle speed (m/s): through the wheel's rolling radius and the gear."""
        return self.driveline.gear_ratio * 30.0 / (math.pi * self.vehicle.wheel_radius_m)

    @property
    def sha(self) -> str:
        """The first 16 hex digits of the SHA-256 of every value (canonical JSON): the vehicle as a run used it."""
        text = json.dumps(asdict(self), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def with_battery_resistance(self, r_ohm: float) -> Params:
        """The same parameters with another pack internal resistance (`--battery-r-mohm`, the sweep's axis)."""
        return replace(self, battery=replace(self.battery, internal_resistance_ohm=r_ohm))


SECTIONS: dict[str, type] = {
    "vehicle": Vehicle, "driveline": Driveline, "motor": Motor, "battery": Battery, "driver": Driver,
    "auxiliary": Auxiliary,
}  # fmt: skip


# the default vehicle, the paper's shuttle: its file needs the classes above
from plant.vehicle_file import shipped_params  # noqa: E402

DEFAULT = shipped_params("shuttle")
