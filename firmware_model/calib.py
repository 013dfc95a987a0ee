"""The calibration the firmware is built with: integer tables and constants.

Built offline from the plant by `plant.gamma_tables` (the one builder for the
Python module `firmware_model.calibration` and the C `gamma_tables.h/.c`).
Units are the wire's raw units (the DBC's), so that a lookup is a shift:

- speed: 0.25 rpm (Inv_MotorSpeed), demand: 0.25 Nm of total wheel torque
  (Drv_TorqueDemand), V_dc: 0.01 V (Bms_PackVoltage), power: 10 W (BMS_LIMITS);
- every torque the controller computes: 0.01 Nm of motor-shaft torque
  (TrqCmd_Setpoint), int32, truncated toward zero;
- gamma: 1/200 (Vcu_Gamma), uint8 in 0..100.
"""

from __future__ import annotations

from typing import NamedTuple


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
