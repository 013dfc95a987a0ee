"""What the plant's nodes (driver, BMS, inverters) put in their messages: physical values -> raw payloads.

One mapping for the HIL's plant node (which packs the payloads into frames)
and for the offline `--controller fixed` loop (which files them straight into
the VCU's mailbox). Payloads are the signals after CRC and counter, in DBC order.
"""

from __future__ import annotations

from firmware_model.config import DRV_MODE_DRIVE, TICK_MS
from firmware_model.wire_layout import (
    BMS_LIMITS,
    BMS_STATUS,
    DRIVER_DEMAND,
    INV_FL_STATUS,
    MESSAGES,
    VCU_STATUS,
    VCU_TRQ_CMD_FL,
)
from hil.bench.frames import quantiser, scale
from plant.battery import BatteryModel, BatteryState

INVERTERS = tuple(MESSAGES[INV_FL_STATUS.frame_id + w] for w in range(4))  # FL, FR, RL, RR
LIMITS_EVERY = BMS_LIMITS.cycle_ms // TICK_MS  # steps between two BMS_LIMITS
SETPOINT_NM = scale(VCU_TRQ_CMD_FL, "TrqCmd_Setpoint")  # what the inverters read: Nm per raw count
GAMMA_PER_RAW = scale(VCU_STATUS, "Vcu_Gamma")
INV_STANDBY, INV_RUN = 1, 2
FULL_BRAKE_NM = 8000.0  # wheel torque demand at 100 % brake pedal (the pedal is a plausibility signal)

_demand = quantiser(DRIVER_DEMAND, "Drv_TorqueDemand")
_pedal = quantiser(DRIVER_DEMAND, "Drv_BrakeDemand")
_vdc = quantiser(BMS_STATUS, "Bms_PackVoltage")
_current = quantiser(BMS_STATUS, "Bms_PackCurrent")
_soc = quantiser(BMS_STATUS, "Bms_Soc")
_power = quantiser(BMS_LIMITS, "BmsLim_DischargePower")
_limit_a = quantiser(BMS_LIMITS, "BmsLim_DischargeCurrent")
_speed = quantiser(INV_FL_STATUS, "Inv_MotorSpeed")
_torque = quantiser(INV_FL_STATUS, "Inv_TorqueActual")
_inv_current = quantiser(INV_FL_STATUS, "Inv_DcCurrent")


def driver(demand_wheel_nm: float) -> list[int]:
    """DRIVER_DEMAND: in DRIVE and ready; the pedal follows a braking demand."""
    pedal = 100.0 * min(-demand_wheel_nm / FULL_BRAKE_NM, 1.0) if demand_wheel_nm < 0.0 else 0.0
    return [DRV_MODE_DRIVE, 1, _demand(demand_wheel_nm), _pedal(pedal)]


def bms_status(battery: BatteryState) -> list[int]:
    """BMS_STATUS: no fault; terminal voltage, current, SOC in %."""
    return [0, 0, 0, 0, _vdc(battery.v_dc), _current(battery.current_a), _soc(battery.soc * 100.0)]


def bms_limits(bms: BatteryModel, soc: float) -> list[int]:
    """BMS_LIMITS: discharge and charge power and current limits at this SOC."""
    return [
        _power(bms.discharge_limit_w(soc)),
        _power(bms.charge_limit_w(soc)),
        _limit_a(bms.discharge_current_limit_a(soc)),
        _limit_a(bms.charge_current_limit_a(soc)),
    ]


def inverter(enabled: bool, speed_rpm: float, torque_nm: float, dc_current_a: float) -> list[int]:
    """INV_xx_STATUS: RUN when its torque is enabled, no derate."""
    return [INV_RUN if enabled else INV_STANDBY, 0, _speed(speed_rpm), _torque(torque_nm), _inv_current(dc_current_a)]
