"""The calibration the firmware is built with: integer tables and constants.

Built offline from the plant by `plant.gamma_tables` (the one builder for the
Python module `firmware_model.calibration` and the C `gamma_tables.h/.c`).
Units are the wire's raw units (the DBC's), so that a lookup is a shift; the
steps below are the shuttle's, and a bigger vehicle's wire multiplies those of
torque, demand, voltage, current and power (`wire_steps`, `dbc.scaling`), which
only the calibration's constants know:

- speed: 0.25 rpm (Inv_MotorSpeed), demand: 0.25 Nm of total wheel torque
  (Drv_TorqueDemand), V_dc: 0.01 V (Bms_PackVoltage), power: 10 W (BMS_LIMITS,
  `power_lsb_w`);
- every torque the controller computes: 0.01 Nm of motor-shaft torque
  (TrqCmd_Setpoint), int32, truncated toward zero;
- gamma: 1/200 (Vcu_Gamma), uint8 in 0..100.
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path
from typing import NamedTuple

from firmware_model.headroom import headroom_errors


class TableFormat(NamedTuple):
    speed_shift: int  # cell width 2^shift raw speed units
    speed_cells: int
    demand_shift: int
    demand_cells: int
    vdc_origin_raw: int  # V_dc at cell 0's lower edge
    vdc_shift: int
    vdc_cells: int


class Calibration(NamedTuple):
    fmt: TableFormat
    idle_loss: str  # the idle-motor convention the gamma tables were optimised for
    source_hash: str  # of the plant parameters, table format and convention
    source: tuple[str, ...]  # the plant parameters the tables come from, one line each
    gamma_vdclink: bytes  # [speed cell][V_dc cell][demand cell], gamma raw, value at the cell centre
    gamma_vnorm: bytes  # [speed cell][demand cell] at V_norm
    motoring_limit: tuple[int, ...]  # [speed node][V_dc node], 0.01 Nm
    generating_limit: tuple[int, ...]  # [speed node][V_dc node], 0.01 Nm magnitude
    ocv_soc_raw: tuple[int, ...]  # the pack's open-circuit voltage table: SOC nodes, 0.01 % (Bms_Soc)
    ocv_v_raw: tuple[int, ...]  # its voltages, 0.01 V (Bms_PackVoltage)
    max_speed_raw: int  # overspeed: no traction torque at or above
    drive_to_shaft_q14: int  # wheel demand raw -> total shaft 0.01 Nm, Q14, traction (through the gear loss)
    brake_to_shaft_q14: int  # the same when braking (the gear loss on the wheel side)
    brake_share_static_q14: int  # ideal braking distribution: front share at zero deceleration, Q14
    brake_share_slope_q28: int  # its increase per raw unit of braking demand, Q28
    motoring_power_k: int  # torque limit (0.01 Nm) = P (W) * k / speed (raw): k = 100 * eta * 120/pi
    generating_power_k: int  # the same for the charging power: k = 100 / eta * 120/pi
    aux_power_w: int  # auxiliary load assumed beside the motors
    ir_drop_q16: int  # the pack's internal resistance: V_dc raw drop per Bms_PackCurrent raw, Q16 (Eq. 25)
    vdc_fallback_raw: int  # the pack's lowest voltage: the V_dc the limits are taken at when it is unknown
    vdc_plausibility_raw: int  # band of BMS_STATUS's voltage against OCV(SOC) - R I (Eq. 25-26), 0.01 V
    wire_steps: tuple[int, ...]  # the vehicle's wire: shuttle.dbc's steps of torque, demand, voltage, current,
    # power times these (`dbc.scaling.Scales`, in that order)
    power_lsb_w: int  # W per raw count of BmsLim_DischargePower and BmsLim_ChargePower
    aux_current_raw: int  # the auxiliary load at the pack's lowest voltage, in Inv_DcCurrent counts (truncated)
    rate_per_tick: int  # most a setpoint moves in a step: 1 m/s^2 of the vehicle's acceleration (the shuttle's 25 Nm)
    safe_ramp_per_tick: int  # the same in SAFE: 0.2 m/s^2 (the shuttle's 5 Nm)
    motors_per_axle: int  # 2: FL, FR, RL, RR; 1: one per axle, on FL and RL (FR and RR absent, `has_motor`)


# -- the calibration as data (`shuttle-hil tables --out DIR` writes it; the ECU builds and the model take it) --

FILE_FORMAT = "shuttle-hil calibration"
FILE_VERSION = 1
GAMMA_RAW_MAX = 100  # gamma 0.5 in 1/200 (Vcu_Gamma)
UINT16_MAX = 0xFFFF
INT32_RANGE = (-(1 << 31), (1 << 31) - 1)
_TABLES_U16 = ("motoring_limit", "generating_limit", "ocv_soc_raw", "ocv_v_raw")
WIRE_FAMILIES = 5  # torque, demand, voltage, current, power
WIRE_STEP_MAX = 100


class CalibrationError(ValueError):
    """A calibration file that cannot be used; the message is one line naming the file and the field."""


def has_motor(motors_per_axle: int, wheel: int) -> bool:
    """Whether wheel (0 FL, 1 FR, 2 RL, 3 RR) has a motor: every one with two per axle, the left ones with one
    (the axle's motor answers as INV_FL_STATUS, INV_RL_STATUS and takes their commands)."""
    return motors_per_axle == 2 or wheel % 2 == 0


def to_json(cal: Calibration) -> str:
    """The calibration as one JSON document (tables as arrays, gamma as hex)."""
    doc = {"format": FILE_FORMAT, "version": FILE_VERSION, "fmt": cal.fmt._asdict()}
    for name in Calibration._fields[1:]:
        value = getattr(cal, name)
        doc[name] = value.hex() if isinstance(value, bytes) else list(value) if isinstance(value, tuple) else value
    return json.dumps(doc, indent=1) + "\n"


def from_json(text: str, where: str) -> Calibration:
    """A calibration from `to_json`'s text, every field checked: its type, its C type's range, the tables'
    lengths against the format (`where` names the file in messages)."""

    def refuse(field: str, rule: str) -> CalibrationError:
        return CalibrationError(f"{where}: {field}: {rule}")

    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise CalibrationError(f"{where}: not JSON: {exc}") from None
    if not isinstance(doc, dict) or doc.get("format") != FILE_FORMAT or doc.get("version") != FILE_VERSION:
        raise refuse("format", f"must be '{FILE_FORMAT}' version {FILE_VERSION}")
    missing = [f for f in ("fmt", *Calibration._fields[1:]) if f not in doc]
    if missing:
        raise refuse(missing[0], "missing")
    fmt_doc = doc["fmt"]
    if not isinstance(fmt_doc, dict) or set(fmt_doc) != set(TableFormat._fields):
        raise refuse("fmt", f"must have exactly {', '.join(TableFormat._fields)}")
    for name, value in fmt_doc.items():
        lo, hi = (0, UINT16_MAX) if name == "vdc_origin_raw" else (0, 30) if name.endswith("shift") else (1, 255)
        if not _whole(value) or not lo <= value <= hi:
            raise refuse(f"fmt.{name}", f"must be a whole number within {lo}..{hi}, got {value!r}")
    fmt = TableFormat(**{k: fmt_doc[k] for k in TableFormat._fields})
    values: dict = {"fmt": fmt}
    for name in Calibration._fields[1:]:
        values[name] = _field(name, doc[name], refuse)
    cal = Calibration(**values)
    _check_lengths(cal, refuse)
    overflows = headroom_errors(cal)
    if overflows:
        raise refuse("headroom", overflows[0])
    return cal


def _whole(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _field(name: str, value: object, refuse):
    if name in ("idle_loss", "source_hash"):
        if not isinstance(value, str):
            raise refuse(name, "must be text")
        return value
    if name == "source":
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise refuse(name, "must be an array of text")
        return tuple(value)
    if name.startswith("gamma_"):
        try:
            data = bytes.fromhex(value) if isinstance(value, str) else None
        except ValueError:
            data = None
        if data is None or any(g > GAMMA_RAW_MAX for g in data):
            raise refuse(name, f"must be hex bytes of gamma raw 0..{GAMMA_RAW_MAX}")
        return data
    if name == "wire_steps":
        if not isinstance(value, list) or len(value) != WIRE_FAMILIES or not all(
            _whole(v) and 1 <= v <= WIRE_STEP_MAX for v in value
        ):
            raise refuse(name, f"must be {WIRE_FAMILIES} whole multipliers 1..{WIRE_STEP_MAX}")
        return tuple(value)
    if name == "motors_per_axle" and value not in (1, 2):
        raise refuse(name, f"must be 1 or 2, got {value!r}")
    if name == "power_lsb_w" and not (_whole(value) and value >= 1):
        raise refuse(name, f"must be a whole number of W >= 1, got {value!r}")
    if name in ("rate_per_tick", "safe_ramp_per_tick") and not (_whole(value) and value >= 1):
        raise refuse(name, f"must be a whole number of counts >= 1 (a setpoint that cannot move), got {value!r}")
    if name == "aux_current_raw" and not (_whole(value) and value >= 0):
        raise refuse(name, f"must be a whole number of counts >= 0, got {value!r}")
    if name in _TABLES_U16:
        if not isinstance(value, list) or not value or not all(_whole(v) and 0 <= v <= UINT16_MAX for v in value):
            raise refuse(name, "must be a non-empty array of whole numbers 0..65535")
        return tuple(value)
    lo, hi = INT32_RANGE
    if not _whole(value) or not lo <= value <= hi:
        raise refuse(name, f"must be a whole number within int32, got {value!r}")
    return value


def _check_lengths(cal: Calibration, refuse) -> None:
    f = cal.fmt
    expected = {
        "gamma_vdclink": f.speed_cells * f.vdc_cells * f.demand_cells,
        "gamma_vnorm": f.speed_cells * f.demand_cells,
        "motoring_limit": (f.speed_cells + 1) * (f.vdc_cells + 1),
        "generating_limit": (f.speed_cells + 1) * (f.vdc_cells + 1),
        "ocv_v_raw": len(cal.ocv_soc_raw),
    }
    for name, n in expected.items():
        if len(getattr(cal, name)) != n:
            raise refuse(name, f"must have {n} entries for the table format, got {len(getattr(cal, name))}")
    soc = cal.ocv_soc_raw
    if len(soc) < 2 or any(a >= b for a, b in itertools.pairwise(soc)):
        raise refuse("ocv_soc_raw", "must increase strictly (at least 2 nodes)")


def load(path: str | Path) -> Calibration:
    """A calibration file (`tables --out DIR` writes DIR/calibration.json)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise CalibrationError(f"calibration file not found: {p}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise CalibrationError(f"cannot read calibration file {p}: {exc}") from None
    return from_json(text, str(p))
