"""What the plant's nodes (driver, BMS, inverters) put in their messages: physical values -> raw payloads.

One mapping for the HIL's plant node (which packs the payloads into frames)
and for the offline `--controller fixed` loop (which files them straight into
the VCU's mailbox), on the vehicle's wire (`dbc.scaling`: its steps of torque,
voltage, current and power). Payloads are the signals after CRC and counter, in
DBC order.
"""

from __future__ import annotations

from dbc.scaling import UNIT, Scales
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
GAMMA_PER_RAW = scale(VCU_STATUS, "Vcu_Gamma")
INV_STANDBY, INV_RUN = 1, 2


class PlantSignals:
    """The plant's payloads on one vehicle's wire."""

    def __init__(self, scales: Scales = UNIT) -> None:
        self.scales = scales
        self.setpoint_nm = scale(VCU_TRQ_CMD_FL, "TrqCmd_Setpoint", scales)  # what the inverters read per count
        # wheel torque demand at 100 % brake pedal: the top of the demand's range (the pedal is a plausibility signal)
        demand = next(s for s in DRIVER_DEMAND.signals if s.name == "Drv_TorqueDemand")
        self.full_brake_nm = demand.raw_max * scale(DRIVER_DEMAND, "Drv_TorqueDemand", scales)
        self._demand = quantiser(DRIVER_DEMAND, "Drv_TorqueDemand", scales)
        self._pedal = quantiser(DRIVER_DEMAND, "Drv_BrakeDemand", scales)
        self._vdc = quantiser(BMS_STATUS, "Bms_PackVoltage", scales)
        self._current = quantiser(BMS_STATUS, "Bms_PackCurrent", scales)
        self._soc = quantiser(BMS_STATUS, "Bms_Soc", scales)
        self._power = quantiser(BMS_LIMITS, "BmsLim_DischargePower", scales)
        self._limit_a = quantiser(BMS_LIMITS, "BmsLim_DischargeCurrent", scales)
        self._speed = quantiser(INV_FL_STATUS, "Inv_MotorSpeed", scales)
        self._torque = quantiser(INV_FL_STATUS, "Inv_TorqueActual", scales)
        self._inv_current = quantiser(INV_FL_STATUS, "Inv_DcCurrent", scales)

    def __reduce__(self) -> tuple:
        """Pickled as its wire (a snapshot holds the plant's port, `hil.bench.snapshot`; the quantisers are
        closures)."""
        return PlantSignals, (self.scales,)

    def driver(self, demand_wheel_nm: float) -> list[int]:
        """DRIVER_DEMAND: in DRIVE and ready; the pedal follows a braking demand."""
        pedal = 100.0 * min(-demand_wheel_nm / self.full_brake_nm, 1.0) if demand_wheel_nm < 0.0 else 0.0
        return [DRV_MODE_DRIVE, 1, self._demand(demand_wheel_nm), self._pedal(pedal)]

    def bms_status(self, battery: BatteryState) -> list[int]:
        """BMS_STATUS: no fault; terminal voltage, current, SOC in %."""
        return [0, 0, 0, 0, self._vdc(battery.v_dc), self._current(battery.current_a), self._soc(battery.soc * 100.0)]

    def bms_limits(self, bms: BatteryModel, soc: float) -> list[int]:
        """BMS_LIMITS: discharge and charge power and current limits at this SOC."""
        return [
            self._power(bms.discharge_limit_w(soc)),
            self._power(bms.charge_limit_w(soc)),
            self._limit_a(bms.discharge_current_limit_a(soc)),
            self._limit_a(bms.charge_current_limit_a(soc)),
        ]

    def inverter(self, enabled: bool, speed_rpm: float, torque_nm: float, dc_current_a: float) -> list[int]:
        """INV_xx_STATUS: RUN when its torque is enabled, no derate."""
        state = INV_RUN if enabled else INV_STANDBY
        return [state, 0, self._speed(speed_rpm), self._torque(torque_nm), self._inv_current(dc_current_a)]
