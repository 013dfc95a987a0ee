"""A vehicle's wire: `shuttle.dbc` with the physical step of its torque, voltage, current and power signals
multiplied to carry a bigger vehicle's figures.

Only a signal's factor and its physical range change (both by the same whole multiplier); its bits, raw range,
E2E and cycle stay, so the firmware, which works in raw counts, is the same code for every vehicle and only its
calibration carries the units (`firmware_model.calib`).  Signals that the firmware compares with each other in
raw counts move together: the commanded and achieved torques; the pack's and the inverters' currents (the V_dc
estimate adds one to the other, x10) and the BMS's current limits; BMS_STATUS's voltage and the voltage the VCU
reports.  A multiplier is the smallest whole number that carries the vehicle's figure (`plant.wire_fit`), so the
step is the finest the signal's bits allow, and at most `MULTIPLIER_MAX`; a step stays a decimal (0.01 Nm x 3 =
0.03 Nm), exact.  With every multiplier 1 the text is `shuttle.dbc` itself, byte for byte.
"""

from __future__ import annotations

import functools
import re
from decimal import Decimal
from typing import NamedTuple

import cantools

from dbc import dbc_text

MULTIPLIER_MAX = 100


class Scales(NamedTuple):
    """Whole multipliers of shuttle.dbc's steps, one per family of signals (`FAMILIES`)."""

    torque: int = 1
    demand: int = 1
    voltage: int = 1
    current: int = 1
    power: int = 1

    def describe(self) -> str:
        changed = [f"{name} x{m}" for name, m in zip(self._fields, self, strict=True) if m != 1]
        return "steps of " + ", ".join(changed) if changed else "its own steps"


UNIT = Scales()

FAMILIES: dict[str, tuple[str, ...]] = {
    "torque": ("TrqCmd_Setpoint", "Inv_TorqueActual"),
    "demand": ("Drv_TorqueDemand",),
    "voltage": ("Bms_PackVoltage", "Vcu_VdcUsed"),
    "current": ("Bms_PackCurrent", "Inv_DcCurrent", "BmsLim_DischargeCurrent", "BmsLim_ChargeCurrent"),
    "power": ("BmsLim_DischargePower", "BmsLim_ChargePower"),
}
_FAMILY_OF = {signal: family for family, signals in FAMILIES.items() for signal in signals}

# SG_ name : start|length@order sign (factor,offset) [min|max]
_SG = re.compile(r"^( SG_ (\w+) : \S+ \()([^,]+),([^)]+)\) \[([^|]+)\|([^\]]+)\]", re.MULTILINE)


def multiplier(scales: Scales, signal: str) -> int:
    """The multiplier of a signal's step (1 for signals outside `FAMILIES`)."""
    family = _FAMILY_OF.get(signal)
    return 1 if family is None else getattr(scales, family)


def _times(number: str, m: int) -> str:
    value = Decimal(number) * m
    return format(value.normalize(), "f") if value != value.to_integral() else str(int(value))


def derived_text(scales: Scales, vehicle: str = "") -> str:
    """The DBC of a vehicle's wire (`shuttle.dbc` when every multiplier is 1)."""
    text = dbc_text()
    if scales == UNIT:
        return text

    def scaled(match: re.Match) -> str:
        head, name, factor, offset, low, high = match.groups()
        m = multiplier(scales, name)
        return f"{head}{_times(factor, m)},{offset}) [{_times(low, m)}|{_times(high, m)}]"

    text = _SG.sub(scaled, text)
    note = (
        f"Derived for vehicle '{vehicle}' from shuttle.dbc: the steps of {scales.describe()} (dbc.scaling); "
        "the message comments give the shuttle's steps. "
    )
    return text.replace('CM_ "', 'CM_ "' + note, 1)


@functools.lru_cache(maxsize=8)
def database(scales: Scales = UNIT) -> cantools.database.can.Database:
    """The parsed DBC of a vehicle's wire (strict, as `dbc.database`)."""
    return cantools.database.load_string(derived_text(scales), database_format="dbc", strict=True)
