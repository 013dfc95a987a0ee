"""Table lookups: gamma_opt by cell (a shift), torque limits by bilinear interpolation.

Inputs are raw wire values (speed >= 0 in 0.25 rpm; V_dc and demand > 0 in their
counts: 0.01 V and 0.25 Nm on the shuttle's wire, the vehicle's steps on its own,
`calib.wire_steps`); outputs gamma raw (1/200) and torques in TrqCmd_Setpoint counts.
"""

from __future__ import annotations

from firmware_model.calib import Calibration
from firmware_model.cint import div, i32, mul, shr
from firmware_model.config import VDCLINK, VNORM
from firmware_model.io import BMS_CURRENT_RANGE


def _cell(raw: int, shift: int, cells: int) -> int:
    """Cell of a non-negative raw value, the last one above the table."""
    index = shr(raw, shift)
    return cells - 1 if index >= cells else index


def _vdc_offset(cal: Calibration, vdc_raw: int) -> int:
    offset = vdc_raw - cal.fmt.vdc_origin_raw
    return offset if offset > 0 else 0


def gamma_raw(cal: Calibration, strategy: int, speed_raw: int, vdc_raw: int, demand_raw: int) -> int:
    f = cal.fmt
    i = _cell(speed_raw, f.speed_shift, f.speed_cells)
    k = _cell(demand_raw, f.demand_shift, f.demand_cells)
    if strategy == VDCLINK:
        j = _cell(_vdc_offset(cal, vdc_raw), f.vdc_shift, f.vdc_cells)
        return cal.gamma_vdclink[(i * f.vdc_cells + j) * f.demand_cells + k]
    if strategy == VNORM:
        return cal.gamma_vnorm[i * f.demand_cells + k]
    return 100  # uniform: gamma = 0.5


def _node(raw: int, shift: int, cells: int) -> tuple[int, int]:
    """Lower node and fraction (0 .. 2^shift) of a non-negative raw value; held at the last node."""
    index = shr(raw, shift)
    if index >= cells:
        return cells - 1, 1 << shift
    return index, raw - (index << shift)


def _bilinear(table: tuple[int, ...], cal: Calibration, speed_raw: int, vdc_raw: int) -> int:
    f = cal.fmt
    i, fs = _node(speed_raw, f.speed_shift, f.speed_cells)
    j, fv = _node(_vdc_offset(cal, vdc_raw), f.vdc_shift, f.vdc_cells)
    stride = f.vdc_cells + 1
    n00, n01 = table[i * stride + j], table[i * stride + j + 1]
    n10, n11 = table[(i + 1) * stride + j], table[(i + 1) * stride + j + 1]
    low = i32(n00 + div(mul(n10 - n00, fs), 1 << f.speed_shift))  # along speed at node j
    high = i32(n01 + div(mul(n11 - n01, fs), 1 << f.speed_shift))  # at node j + 1
    return i32(low + div(mul(high - low, fv), 1 << f.vdc_shift))


def torque_limits(cal: Calibration, speed_raw: int, vdc_raw: int) -> tuple[int, int]:
    """(motoring, generating) shaft-torque limits, 0.01 Nm, both >= 0; no traction at overspeed."""
    motoring = 0 if speed_raw >= cal.max_speed_raw else _bilinear(cal.motoring_limit, cal, speed_raw, vdc_raw)
    return motoring, _bilinear(cal.generating_limit, cal, speed_raw, vdc_raw)


def ocv_raw(cal: Calibration, soc_raw: int) -> int:
    """The pack's open-circuit voltage (Bms_PackVoltage counts) at a SOC (0.01 %), linear between nodes, flat
    outside."""
    nodes, volts = cal.ocv_soc_raw, cal.ocv_v_raw
    if soc_raw <= nodes[0]:
        return volts[0]
    if soc_raw >= nodes[-1]:
        return volts[-1]
    i = 0
    while soc_raw > nodes[i + 1]:
        i += 1
    return volts[i] + div(mul(volts[i + 1] - volts[i], soc_raw - nodes[i]), nodes[i + 1] - nodes[i])


def expected_vdc_raw(cal: Calibration, current_raw: int, soc_raw: int) -> int:
    """The pack's terminal voltage (Bms_PackVoltage counts) at this current and SOC: OCV(SOC) - R I (Eq. 25-26)."""
    return ocv_raw(cal, soc_raw) - div(mul(current_raw, cal.ir_drop_q16), 1 << 16)


def vdc_plausible(cal: Calibration, vdc_raw: int, current_raw: int, soc_raw: int) -> bool:
    """V_dc within the calibration's band of OCV(SOC) - R I, all three from BMS_STATUS."""
    deviation = vdc_raw - expected_vdc_raw(cal, current_raw, soc_raw)
    return -cal.vdc_plausibility_raw <= deviation <= cal.vdc_plausibility_raw


def vdc_now_raw(cal: Calibration, vdc_raw: int, current_raw: int, inverter_current_raw: list[int]) -> int:
    """V_dc (Bms_PackVoltage counts) as the link stands now: BMS_STATUS's reading lowered by R times the rise of
    the current since it was taken (Eq. 25; OCV moves by microvolts in a few steps).  The current now is the
    inverters' DC currents (Inv_DcCurrent counts, the shuttle's 0.01 A) and the auxiliary load taken at the
    pack's floor (so never less than it draws); BMS_STATUS's counts are ten of them (0.1 A).  A frame that came
    late in sequence, which E2E cannot tell from a fresh one, is as old as its reading: this keeps the limits
    from a V_dc above the sagging link.  Never raised; the rise is held to Bms_PackCurrent's range (the int32
    headroom of the plausibility check's product)."""
    now_ca = inverter_current_raw[0] + inverter_current_raw[1] + inverter_current_raw[2] + inverter_current_raw[3]
    rise_da = div(now_ca + cal.aux_current_raw - mul(current_raw, 10), 10)
    if rise_da <= 0:
        return vdc_raw
    rise_da = min(rise_da, BMS_CURRENT_RANGE[1])
    return vdc_raw - div(mul(rise_da, cal.ir_drop_q16), 1 << 16)
