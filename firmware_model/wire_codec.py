"""GENERATED from dbc/shuttle.dbc (sha256 378e9a9c787ebe01) by dbc/codegen.py: do not edit.

Straight-line integer pack and unpack per message, with C semantics: a raw value is
masked to its length before it is shifted in; a signed one is sign-extended by
subtracting 2^length. The CRC is E2E Profile 1's (`firmware_model.e2e`), unrolled.
"""

from firmware_model.e2e import CRC8_TABLE as _T
from firmware_model.layout import Codec


def pack_vcu_trq_cmd_fl(counter: int, trq_cmd_enable: int, trq_cmd_mode: int, trq_cmd_setpoint: int) -> bytearray:
    """VCU_TRQ_CMD_FL: raw payload -> frame, alive counter and CRC filled."""
    b = ((counter & 0xF) << 8 | (trq_cmd_enable & 0x1) << 12 | (trq_cmd_mode & 0x3) << 13 | (trq_cmd_setpoint & 0xFFFF) << 16).to_bytes(4, "little")
    frame = bytearray(b)
    frame[0] = _T[_T[_T[0x71 ^ b[1]] ^ b[2]] ^ b[3]]
    return frame


def crc_vcu_trq_cmd_fl(d: bytes) -> int:
    """VCU_TRQ_CMD_FL: the CRC byte 0 must hold."""
    return _T[_T[_T[0x71 ^ d[1]] ^ d[2]] ^ d[3]]


def unpack_vcu_trq_cmd_fl(d: bytes) -> list[int] | None:
    """VCU_TRQ_CMD_FL: frame -> raw signals in DBC order; None if one is outside its DBC range."""
    w = int.from_bytes(d, "little")
    trq_cmd_enable = w >> 12 & 0x1
    trq_cmd_mode = w >> 13 & 0x3
    if trq_cmd_mode > 2:
        return None
    trq_cmd_setpoint = w >> 16 & 0xFFFF
    if trq_cmd_setpoint >= 0x8000:
        trq_cmd_setpoint -= 0x10000
    if not -20000 <= trq_cmd_setpoint <= 20000:
        return None
    return [d[0], w >> 8 & 0xF, trq_cmd_enable, trq_cmd_mode, trq_cmd_setpoint]


def pack_vcu_trq_cmd_fr(counter: int, trq_cmd_enable: int, trq_cmd_mode: int, trq_cmd_setpoint: int) -> bytearray:
    """VCU_TRQ_CMD_FR: raw payload -> frame, alive counter and CRC filled."""
    b = ((counter & 0xF) << 8 | (trq_cmd_enable & 0x1) << 12 | (trq_cmd_mode & 0x3) << 13 | (trq_cmd_setpoint & 0xFFFF) << 16).to_bytes(4, "little")
    frame = bytearray(b)
    frame[0] = _T[_T[_T[0x3D ^ b[1]] ^ b[2]] ^ b[3]]
    return frame


def crc_vcu_trq_cmd_fr(d: bytes) -> int:
    """VCU_TRQ_CMD_FR: the CRC byte 0 must hold."""
    return _T[_T[_T[0x3D ^ d[1]] ^ d[2]] ^ d[3]]


def unpack_vcu_trq_cmd_fr(d: bytes) -> list[int] | None:
    """VCU_TRQ_CMD_FR: frame -> raw signals in DBC order; None if one is outside its DBC range."""
    w = int.from_bytes(d, "little")
    trq_cmd_enable = w >> 12 & 0x1
    trq_cmd_mode = w >> 13 & 0x3
    if trq_cmd_mode > 2:
        return None
    trq_cmd_setpoint = w >> 16 & 0xFFFF
    if trq_cmd_setpoint >= 0x8000:
        trq_cmd_setpoint -= 0x10000
    if not -20000 <= trq_cmd_setpoint <= 20000:
        return None
    return [d[0], w >> 8 & 0xF, trq_cmd_enable, trq_cmd_mode, trq_cmd_setpoint]


def pack_vcu_trq_cmd_rl(counter: int, trq_cmd_enable: int, trq_cmd_mode: int, trq_cmd_setpoint: int) -> bytearray:
    """VCU_TRQ_CMD_RL: raw payload -> frame, alive counter and CRC filled."""
    b = ((counter & 0xF) << 8 | (trq_cmd_enable & 0x1) << 12 | (trq_cmd_mode & 0x3) << 13 | (trq_cmd_setpoint & 0xFFFF) << 16).to_bytes(4, "little")
    frame = bytearray(b)
    frame[0] = _T[_T[_T[0xE9 ^ b[1]] ^ b[2]] ^ b[3]]
    return frame


def crc_vcu_trq_cmd_rl(d: bytes) -> int:
    """VCU_TRQ_CMD_RL: the CRC byte 0 must hold."""
    return _T[_T[_T[0xE9 ^ d[1]] ^ d[2]] ^ d[3]]


def unpack_vcu_trq_cmd_rl(d: bytes) -> list[int] | None:
    """VCU_TRQ_CMD_RL: frame -> raw signals in DBC order; None if one is outside its DBC range."""
    w = int.from_bytes(d, "little")
    trq_cmd_enable = w >> 12 & 0x1
    trq_cmd_mode = w >> 13 & 0x3
    if trq_cmd_mode > 2:
        return None
    trq_cmd_setpoint = w >> 16 & 0xFFFF
    if trq_cmd_setpoint >= 0x8000:
        trq_cmd_setpoint -= 0x10000
    if not -20000 <= trq_cmd_setpoint <= 20000:
        return None
    return [d[0], w >> 8 & 0xF, trq_cmd_enable, trq_cmd_mode, trq_cmd_setpoint]


def pack_vcu_trq_cmd_rr(counter: int, trq_cmd_enable: int, trq_cmd_mode: int, trq_cmd_setpoint: int) -> bytearray:
    """VCU_TRQ_CMD_RR: raw payload -> frame, alive counter and CRC filled."""
    b = ((counter & 0xF) << 8 | (trq_cmd_enable & 0x1) << 12 | (trq_cmd_mode & 0x3) << 13 | (trq_cmd_setpoint & 0xFFFF) << 16).to_bytes(4, "little")
    frame = bytearray(b)
    frame[0] = _T[_T[_T[0xA5 ^ b[1]] ^ b[2]] ^ b[3]]
    return frame


def crc_vcu_trq_cmd_rr(d: bytes) -> int:
    """VCU_TRQ_CMD_RR: the CRC byte 0 must hold."""
    return _T[_T[_T[0xA5 ^ d[1]] ^ d[2]] ^ d[3]]


def unpack_vcu_trq_cmd_rr(d: bytes) -> list[int] | None:
    """VCU_TRQ_CMD_RR: frame -> raw signals in DBC order; None if one is outside its DBC range."""
    w = int.from_bytes(d, "little")
    trq_cmd_enable = w >> 12 & 0x1
    trq_cmd_mode = w >> 13 & 0x3
    if trq_cmd_mode > 2:
        return None
    trq_cmd_setpoint = w >> 16 & 0xFFFF
    if trq_cmd_setpoint >= 0x8000:
        trq_cmd_setpoint -= 0x10000
    if not -20000 <= trq_cmd_setpoint <= 20000:
        return None
    return [d[0], w >> 8 & 0xF, trq_cmd_enable, trq_cmd_mode, trq_cmd_setpoint]


def pack_driver_demand(counter: int, drv_mode: int, drv_ready: int, drv_torque_demand: int, drv_brake_demand: int) -> bytearray:
    """DRIVER_DEMAND: raw payload -> frame, alive counter and CRC filled."""
    b = ((counter & 0xF) << 8 | (drv_mode & 0x3) << 12 | (drv_ready & 0x1) << 14 | (drv_torque_demand & 0xFFFF) << 16 | (drv_brake_demand & 0xFF) << 32).to_bytes(5, "little")
    frame = bytearray(b)
    frame[0] = _T[_T[_T[_T[0xD0 ^ b[1]] ^ b[2]] ^ b[3]] ^ b[4]]
    return frame


def crc_driver_demand(d: bytes) -> int:
    """DRIVER_DEMAND: the CRC byte 0 must hold."""
    return _T[_T[_T[_T[0xD0 ^ d[1]] ^ d[2]] ^ d[3]] ^ d[4]]


def unpack_driver_demand(d: bytes) -> list[int] | None:
    """DRIVER_DEMAND: frame -> raw signals in DBC order; None if one is outside its DBC range."""
    w = int.from_bytes(d, "little")
    drv_mode = w >> 12 & 0x3
    if drv_mode > 2:
        return None
    drv_ready = w >> 14 & 0x1
    drv_torque_demand = w >> 16 & 0xFFFF
    if drv_torque_demand >= 0x8000:
        drv_torque_demand -= 0x10000
    if not -32000 <= drv_torque_demand <= 32000:
        return None
    drv_brake_demand = w >> 32 & 0xFF
    if drv_brake_demand > 200:
        return None
    return [d[0], w >> 8 & 0xF, drv_mode, drv_ready, drv_torque_demand, drv_brake_demand]


def pack_bms_status(counter: int, bms_flt_over_voltage: int, bms_flt_under_voltage: int, bms_flt_over_current: int, bms_flt_over_temp: int, bms_pack_voltage: int, bms_pack_current: int, bms_soc: int) -> bytearray:
    """BMS_STATUS: raw payload -> frame, alive counter and CRC filled."""
    b = ((counter & 0xF) << 8 | (bms_flt_over_voltage & 0x1) << 12 | (bms_flt_under_voltage & 0x1) << 13 | (bms_flt_over_current & 0x1) << 14 | (bms_flt_over_temp & 0x1) << 15 | (bms_pack_voltage & 0xFFFF) << 16 | (bms_pack_current & 0xFFFF) << 32 | (bms_soc & 0xFFFF) << 48).to_bytes(8, "little")
    frame = bytearray(b)
    frame[0] = _T[_T[_T[_T[_T[_T[_T[0x64 ^ b[1]] ^ b[2]] ^ b[3]] ^ b[4]] ^ b[5]] ^ b[6]] ^ b[7]]
    return frame


def crc_bms_status(d: bytes) -> int:
    """BMS_STATUS: the CRC byte 0 must hold."""
    return _T[_T[_T[_T[_T[_T[_T[0x64 ^ d[1]] ^ d[2]] ^ d[3]] ^ d[4]] ^ d[5]] ^ d[6]] ^ d[7]]


def unpack_bms_status(d: bytes) -> list[int] | None:
    """BMS_STATUS: frame -> raw signals in DBC order; None if one is outside its DBC range."""
    w = int.from_bytes(d, "little")
    bms_flt_over_voltage = w >> 12 & 0x1
    bms_flt_under_voltage = w >> 13 & 0x1
    bms_flt_over_current = w >> 14 & 0x1
    bms_flt_over_temp = w >> 15 & 0x1
    bms_pack_voltage = w >> 16 & 0xFFFF
    if bms_pack_voltage > 20000:
        return None
    bms_pack_current = w >> 32 & 0xFFFF
    if bms_pack_current >= 0x8000:
        bms_pack_current -= 0x10000
    if not -15000 <= bms_pack_current <= 15000:
        return None
    bms_soc = w >> 48 & 0xFFFF
    if bms_soc > 10000:
        return None
    return [d[0], w >> 8 & 0xF, bms_flt_over_voltage, bms_flt_under_voltage, bms_flt_over_current, bms_flt_over_temp, bms_pack_voltage, bms_pack_current, bms_soc]


def pack_bms_limits(counter: int, bms_lim_discharge_power: int, bms_lim_charge_power: int, bms_lim_discharge_current: int, bms_lim_charge_current: int) -> bytearray:
    """BMS_LIMITS: raw payload -> frame, alive counter and CRC filled."""
    b = ((counter & 0xF) << 8 | (bms_lim_discharge_power & 0xFFFF) << 16 | (bms_lim_charge_power & 0xFFFF) << 32 | (bms_lim_discharge_current & 0xFF) << 48 | (bms_lim_charge_current & 0xFF) << 56).to_bytes(8, "little")
    frame = bytearray(b)
    frame[0] = _T[_T[_T[_T[_T[_T[_T[0x28 ^ b[1]] ^ b[2]] ^ b[3]] ^ b[4]] ^ b[5]] ^ b[6]] ^ b[7]]
    return frame


def crc_bms_limits(d: bytes) -> int:
    """BMS_LIMITS: the CRC byte 0 must hold."""
    return _T[_T[_T[_T[_T[_T[_T[0x28 ^ d[1]] ^ d[2]] ^ d[3]] ^ d[4]] ^ d[5]] ^ d[6]] ^ d[7]]


def unpack_bms_limits(d: bytes) -> list[int] | None:
    """BMS_LIMITS: frame -> raw signals in DBC order; None if one is outside its DBC range."""
    w = int.from_bytes(d, "little")
    bms_lim_discharge_power = w >> 16 & 0xFFFF
    if bms_lim_discharge_power > 20000:
        return None
    bms_lim_charge_power = w >> 32 & 0xFFFF
    if bms_lim_charge_power > 20000:
        return None
    bms_lim_discharge_current = w >> 48 & 0xFF
    if bms_lim_discharge_current > 250:
        return None
    bms_lim_charge_current = w >> 56 & 0xFF
    if bms_lim_charge_current > 250:
        return None
    return [d[0], w >> 8 & 0xF, bms_lim_discharge_power, bms_lim_charge_power, bms_lim_discharge_current, bms_lim_charge_current]


def pack_inv_fl_status(counter: int, inv_state: int, inv_derate: int, inv_motor_speed: int, inv_torque_actual: int, inv_dc_current: int) -> bytearray:
    """INV_FL_STATUS: raw payload -> frame, alive counter and CRC filled."""
    b = ((counter & 0xF) << 8 | (inv_state & 0x7) << 12 | (inv_derate & 0x1) << 15 | (inv_motor_speed & 0xFFFF) << 16 | (inv_torque_actual & 0xFFFF) << 32 | (inv_dc_current & 0xFFFF) << 48).to_bytes(8, "little")
    frame = bytearray(b)
    frame[0] = _T[_T[_T[_T[_T[_T[_T[0xA5 ^ b[1]] ^ b[2]] ^ b[3]] ^ b[4]] ^ b[5]] ^ b[6]] ^ b[7]]
    return frame


def crc_inv_fl_status(d: bytes) -> int:
    """INV_FL_STATUS: the CRC byte 0 must hold."""
    return _T[_T[_T[_T[_T[_T[_T[0xA5 ^ d[1]] ^ d[2]] ^ d[3]] ^ d[4]] ^ d[5]] ^ d[6]] ^ d[7]]


def unpack_inv_fl_status(d: bytes) -> list[int] | None:
    """INV_FL_STATUS: frame -> raw signals in DBC order; None if one is outside its DBC range."""
    w = int.from_bytes(d, "little")
    inv_state = w >> 12 & 0x7
    if inv_state > 3:
        return None
    inv_derate = w >> 15 & 0x1
    inv_motor_speed = w >> 16 & 0xFFFF
    if inv_motor_speed >= 0x8000:
        inv_motor_speed -= 0x10000
    if not -32000 <= inv_motor_speed <= 32000:
        return None
    inv_torque_actual = w >> 32 & 0xFFFF
    if inv_torque_actual >= 0x8000:
        inv_torque_actual -= 0x10000
    if not -30000 <= inv_torque_actual <= 30000:
        return None
    inv_dc_current = w >> 48 & 0xFFFF
    if inv_dc_current >= 0x8000:
        inv_dc_current -= 0x10000
    if not -30000 <= inv_dc_current <= 30000:
        return None
    return [d[0], w >> 8 & 0xF, inv_state, inv_derate, inv_motor_speed, inv_torque_actual, inv_dc_current]


def pack_inv_fr_status(counter: int, inv_state: int, inv_derate: int, inv_motor_speed: int, inv_torque_actual: int, inv_dc_current: int) -> bytearray:
    """INV_FR_STATUS: raw payload -> frame, alive counter and CRC filled."""
    b = ((counter & 0xF) << 8 | (inv_state & 0x7) << 12 | (inv_derate & 0x1) << 15 | (inv_motor_speed & 0xFFFF) << 16 | (inv_torque_actual & 0xFFFF) << 32 | (inv_dc_current & 0xFFFF) << 48).to_bytes(8, "little")
    frame = bytearray(b)
    frame[0] = _T[_T[_T[_T[_T[_T[_T[0xE9 ^ b[1]] ^ b[2]] ^ b[3]] ^ b[4]] ^ b[5]] ^ b[6]] ^ b[7]]
    return frame


def crc_inv_fr_status(d: bytes) -> int:
    """INV_FR_STATUS: the CRC byte 0 must hold."""
    return _T[_T[_T[_T[_T[_T[_T[0xE9 ^ d[1]] ^ d[2]] ^ d[3]] ^ d[4]] ^ d[5]] ^ d[6]] ^ d[7]]


def unpack_inv_fr_status(d: bytes) -> list[int] | None:
    """INV_FR_STATUS: frame -> raw signals in DBC order; None if one is outside its DBC range."""
    w = int.from_bytes(d, "little")
    inv_state = w >> 12 & 0x7
    if inv_state > 3:
        return None
    inv_derate = w >> 15 & 0x1
    inv_motor_speed = w >> 16 & 0xFFFF
    if inv_motor_speed >= 0x8000:
        inv_motor_speed -= 0x10000
    if not -32000 <= inv_motor_speed <= 32000:
        return None
    inv_torque_actual = w >> 32 & 0xFFFF
    if inv_torque_actual >= 0x8000:
        inv_torque_actual -= 0x10000
    if not -30000 <= inv_torque_actual <= 30000:
        return None
    inv_dc_current = w >> 48 & 0xFFFF
    if inv_dc_current >= 0x8000:
        inv_dc_current -= 0x10000
    if not -30000 <= inv_dc_current <= 30000:
        return None
    return [d[0], w >> 8 & 0xF, inv_state, inv_derate, inv_motor_speed, inv_torque_actual, inv_dc_current]


def pack_inv_rl_status(counter: int, inv_state: int, inv_derate: int, inv_motor_speed: int, inv_torque_actual: int, inv_dc_current: int) -> bytearray:
    """INV_RL_STATUS: raw payload -> frame, alive counter and CRC filled."""
    b = ((counter & 0xF) << 8 | (inv_state & 0x7) << 12 | (inv_derate & 0x1) << 15 | (inv_motor_speed & 0xFFFF) << 16 | (inv_torque_actual & 0xFFFF) << 32 | (inv_dc_current & 0xFFFF) << 48).to_bytes(8, "little")
    frame = bytearray(b)
    frame[0] = _T[_T[_T[_T[_T[_T[_T[0x3D ^ b[1]] ^ b[2]] ^ b[3]] ^ b[4]] ^ b[5]] ^ b[6]] ^ b[7]]
    return frame


def crc_inv_rl_status(d: bytes) -> int:
    """INV_RL_STATUS: the CRC byte 0 must hold."""
    return _T[_T[_T[_T[_T[_T[_T[0x3D ^ d[1]] ^ d[2]] ^ d[3]] ^ d[4]] ^ d[5]] ^ d[6]] ^ d[7]]


def unpack_inv_rl_status(d: bytes) -> list[int] | None:
    """INV_RL_STATUS: frame -> raw signals in DBC order; None if one is outside its DBC range."""
    w = int.from_bytes(d, "little")
    inv_state = w >> 12 & 0x7
    if inv_state > 3:
        return None
    inv_derate = w >> 15 & 0x1
    inv_motor_speed = w >> 16 & 0xFFFF
    if inv_motor_speed >= 0x8000:
        inv_motor_speed -= 0x10000
    if not -32000 <= inv_motor_speed <= 32000:
        return None
    inv_torque_actual = w >> 32 & 0xFFFF
    if inv_torque_actual >= 0x8000:
        inv_torque_actual -= 0x10000
    if not -30000 <= inv_torque_actual <= 30000:
        return None
    inv_dc_current = w >> 48 & 0xFFFF
    if inv_dc_current >= 0x8000:
        inv_dc_current -= 0x10000
    if not -30000 <= inv_dc_current <= 30000:
        return None
    return [d[0], w >> 8 & 0xF, inv_state, inv_derate, inv_motor_speed, inv_torque_actual, inv_dc_current]


def pack_inv_rr_status(counter: int, inv_state: int, inv_derate: int, inv_motor_speed: int, inv_torque_actual: int, inv_dc_current: int) -> bytearray:
    """INV_RR_STATUS: raw payload -> frame, alive counter and CRC filled."""
    b = ((counter & 0xF) << 8 | (inv_state & 0x7) << 12 | (inv_derate & 0x1) << 15 | (inv_motor_speed & 0xFFFF) << 16 | (inv_torque_actual & 0xFFFF) << 32 | (inv_dc_current & 0xFFFF) << 48).to_bytes(8, "little")
    frame = bytearray(b)
    frame[0] = _T[_T[_T[_T[_T[_T[_T[0x71 ^ b[1]] ^ b[2]] ^ b[3]] ^ b[4]] ^ b[5]] ^ b[6]] ^ b[7]]
    return frame


def crc_inv_rr_status(d: bytes) -> int:
    """INV_RR_STATUS: the CRC byte 0 must hold."""
    return _T[_T[_T[_T[_T[_T[_T[0x71 ^ d[1]] ^ d[2]] ^ d[3]] ^ d[4]] ^ d[5]] ^ d[6]] ^ d[7]]


def unpack_inv_rr_status(d: bytes) -> list[int] | None:
    """INV_RR_STATUS: frame -> raw signals in DBC order; None if one is outside its DBC range."""
    w = int.from_bytes(d, "little")
    inv_state = w >> 12 & 0x7
    if inv_state > 3:
        return None
    inv_derate = w >> 15 & 0x1
    inv_motor_speed = w >> 16 & 0xFFFF
    if inv_motor_speed >= 0x8000:
        inv_motor_speed -= 0x10000
    if not -32000 <= inv_motor_speed <= 32000:
        return None
    inv_torque_actual = w >> 32 & 0xFFFF
    if inv_torque_actual >= 0x8000:
        inv_torque_actual -= 0x10000
    if not -30000 <= inv_torque_actual <= 30000:
        return None
    inv_dc_current = w >> 48 & 0xFFFF
    if inv_dc_current >= 0x8000:
        inv_dc_current -= 0x10000
    if not -30000 <= inv_dc_current <= 30000:
        return None
    return [d[0], w >> 8 & 0xF, inv_state, inv_derate, inv_motor_speed, inv_torque_actual, inv_dc_current]


def pack_vcu_status(counter: int, vcu_mode: int, vcu_strategy: int, vcu_gamma: int, vcu_flt_driver_stale: int, vcu_flt_bms_stale: int, vcu_flt_bms_limits_stale: int, vcu_flt_inv_fl_stale: int, vcu_flt_inv_fr_stale: int, vcu_flt_inv_rl_stale: int, vcu_flt_inv_rr_stale: int, vcu_flt_crc_error: int, vcu_flt_counter_error: int, vcu_flt_out_of_range: int, vcu_flt_speed_implausible: int, vcu_flt_battery_fault: int, vcu_flt_inverter_fault: int, vcu_flt_brake_override: int, vcu_flt_vdc_implausible: int, vcu_flt_auth_error: int, vcu_vdc_used: int) -> bytearray:
    """VCU_STATUS: raw payload -> frame, alive counter and CRC filled."""
    b = ((counter & 0xF) << 8 | (vcu_mode & 0x3) << 12 | (vcu_strategy & 0x3) << 14 | (vcu_gamma & 0xFF) << 16 | (vcu_flt_driver_stale & 0x1) << 24 | (vcu_flt_bms_stale & 0x1) << 25 | (vcu_flt_bms_limits_stale & 0x1) << 26 | (vcu_flt_inv_fl_stale & 0x1) << 27 | (vcu_flt_inv_fr_stale & 0x1) << 28 | (vcu_flt_inv_rl_stale & 0x1) << 29 | (vcu_flt_inv_rr_stale & 0x1) << 30 | (vcu_flt_crc_error & 0x1) << 31 | (vcu_flt_counter_error & 0x1) << 32 | (vcu_flt_out_of_range & 0x1) << 33 | (vcu_flt_speed_implausible & 0x1) << 34 | (vcu_flt_battery_fault & 0x1) << 35 | (vcu_flt_inverter_fault & 0x1) << 36 | (vcu_flt_brake_override & 0x1) << 37 | (vcu_flt_vdc_implausible & 0x1) << 38 | (vcu_flt_auth_error & 0x1) << 39 | (vcu_vdc_used & 0xFFFF) << 40).to_bytes(7, "little")
    frame = bytearray(b)
    frame[0] = _T[_T[_T[_T[_T[_T[0x11 ^ b[1]] ^ b[2]] ^ b[3]] ^ b[4]] ^ b[5]] ^ b[6]]
    return frame


def crc_vcu_status(d: bytes) -> int:
    """VCU_STATUS: the CRC byte 0 must hold."""
    return _T[_T[_T[_T[_T[_T[0x11 ^ d[1]] ^ d[2]] ^ d[3]] ^ d[4]] ^ d[5]] ^ d[6]]


def unpack_vcu_status(d: bytes) -> list[int] | None:
    """VCU_STATUS: frame -> raw signals in DBC order; None if one is outside its DBC range."""
    w = int.from_bytes(d, "little")
    vcu_mode = w >> 12 & 0x3
    if vcu_mode > 2:
        return None
    vcu_strategy = w >> 14 & 0x3
    if vcu_strategy > 2:
        return None
    vcu_gamma = w >> 16 & 0xFF
    if vcu_gamma > 100:
        return None
    vcu_flt_driver_stale = w >> 24 & 0x1
    vcu_flt_bms_stale = w >> 25 & 0x1
    vcu_flt_bms_limits_stale = w >> 26 & 0x1
    vcu_flt_inv_fl_stale = w >> 27 & 0x1
    vcu_flt_inv_fr_stale = w >> 28 & 0x1
    vcu_flt_inv_rl_stale = w >> 29 & 0x1
    vcu_flt_inv_rr_stale = w >> 30 & 0x1
    vcu_flt_crc_error = w >> 31 & 0x1
    vcu_flt_counter_error = w >> 32 & 0x1
    vcu_flt_out_of_range = w >> 33 & 0x1
    vcu_flt_speed_implausible = w >> 34 & 0x1
    vcu_flt_battery_fault = w >> 35 & 0x1
    vcu_flt_inverter_fault = w >> 36 & 0x1
    vcu_flt_brake_override = w >> 37 & 0x1
    vcu_flt_vdc_implausible = w >> 38 & 0x1
    vcu_flt_auth_error = w >> 39 & 0x1
    vcu_vdc_used = w >> 40 & 0xFFFF
    if vcu_vdc_used > 20000:
        return None
    return [d[0], w >> 8 & 0xF, vcu_mode, vcu_strategy, vcu_gamma, vcu_flt_driver_stale, vcu_flt_bms_stale, vcu_flt_bms_limits_stale, vcu_flt_inv_fl_stale, vcu_flt_inv_fr_stale, vcu_flt_inv_rl_stale, vcu_flt_inv_rr_stale, vcu_flt_crc_error, vcu_flt_counter_error, vcu_flt_out_of_range, vcu_flt_speed_implausible, vcu_flt_battery_fault, vcu_flt_inverter_fault, vcu_flt_brake_override, vcu_flt_vdc_implausible, vcu_flt_auth_error, vcu_vdc_used]


def pack_hil_tick(counter: int, hil_tick: int) -> bytearray:
    """HIL_TICK: raw payload -> frame, alive counter and CRC filled."""
    b = ((counter & 0xF) << 8 | (hil_tick & 0xFFFFFFFF) << 16).to_bytes(6, "little")
    frame = bytearray(b)
    frame[0] = _T[_T[_T[_T[_T[0x7C ^ b[1]] ^ b[2]] ^ b[3]] ^ b[4]] ^ b[5]]
    return frame


def crc_hil_tick(d: bytes) -> int:
    """HIL_TICK: the CRC byte 0 must hold."""
    return _T[_T[_T[_T[_T[0x7C ^ d[1]] ^ d[2]] ^ d[3]] ^ d[4]] ^ d[5]]


def unpack_hil_tick(d: bytes) -> list[int] | None:
    """HIL_TICK: frame -> raw signals in DBC order; None if one is outside its DBC range."""
    w = int.from_bytes(d, "little")
    hil_tick = w >> 16 & 0xFFFFFFFF
    return [d[0], w >> 8 & 0xF, hil_tick]


def pack_hil_tick_ack(counter: int, hil_ack_tick: int) -> bytearray:
    """HIL_TICK_ACK: raw payload -> frame, alive counter and CRC filled."""
    b = ((counter & 0xF) << 8 | (hil_ack_tick & 0xFFFFFFFF) << 16).to_bytes(6, "little")
    frame = bytearray(b)
    frame[0] = _T[_T[_T[_T[_T[0x30 ^ b[1]] ^ b[2]] ^ b[3]] ^ b[4]] ^ b[5]]
    return frame


def crc_hil_tick_ack(d: bytes) -> int:
    """HIL_TICK_ACK: the CRC byte 0 must hold."""
    return _T[_T[_T[_T[_T[0x30 ^ d[1]] ^ d[2]] ^ d[3]] ^ d[4]] ^ d[5]]


def unpack_hil_tick_ack(d: bytes) -> list[int] | None:
    """HIL_TICK_ACK: frame -> raw signals in DBC order; None if one is outside its DBC range."""
    w = int.from_bytes(d, "little")
    hil_ack_tick = w >> 16 & 0xFFFFFFFF
    return [d[0], w >> 8 & 0xF, hil_ack_tick]


CODECS: dict[int, Codec] = {
    0x0A0: Codec(pack_vcu_trq_cmd_fl, crc_vcu_trq_cmd_fl, unpack_vcu_trq_cmd_fl),
    0x0A1: Codec(pack_vcu_trq_cmd_fr, crc_vcu_trq_cmd_fr, unpack_vcu_trq_cmd_fr),
    0x0A2: Codec(pack_vcu_trq_cmd_rl, crc_vcu_trq_cmd_rl, unpack_vcu_trq_cmd_rl),
    0x0A3: Codec(pack_vcu_trq_cmd_rr, crc_vcu_trq_cmd_rr, unpack_vcu_trq_cmd_rr),
    0x100: Codec(pack_driver_demand, crc_driver_demand, unpack_driver_demand),
    0x110: Codec(pack_bms_status, crc_bms_status, unpack_bms_status),
    0x111: Codec(pack_bms_limits, crc_bms_limits, unpack_bms_limits),
    0x120: Codec(pack_inv_fl_status, crc_inv_fl_status, unpack_inv_fl_status),
    0x121: Codec(pack_inv_fr_status, crc_inv_fr_status, unpack_inv_fr_status),
    0x122: Codec(pack_inv_rl_status, crc_inv_rl_status, unpack_inv_rl_status),
    0x123: Codec(pack_inv_rr_status, crc_inv_rr_status, unpack_inv_rr_status),
    0x130: Codec(pack_vcu_status, crc_vcu_status, unpack_vcu_status),
    0x7F0: Codec(pack_hil_tick, crc_hil_tick, unpack_hil_tick),
    0x7F1: Codec(pack_hil_tick_ack, crc_hil_tick_ack, unpack_hil_tick_ack),
}
