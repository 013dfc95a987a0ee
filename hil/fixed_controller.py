"""The firmware VCU (Python model or compiled C) in the offline closed loop, fed raw signals.

Each step the plant's values are quantised to the DBC's raw signals as a
sender would put them on the wire (rounded to the signal's step, held in its
range), the VCU steps, and its setpoints come back in Nm.  The BMS limits are
fresh every 10th step (their 100 ms cycle); the others every step.  Offline,
the inverter status carries speed and state; actual torque is the last
command and DC current is 0 (the HIL's inverters report both).
"""

from __future__ import annotations

from pathlib import Path

from firmware_model import config
from firmware_model.calib import Calibration
from firmware_model.calibration import CALIBRATION
from firmware_model.io import Inputs, Outputs
from firmware_model.vcu import Vcu
from firmware_model.wire_layout import BMS_LIMITS, BMS_STATUS, DRIVER_DEMAND, INV_FL_STATUS, VCU_TRQ_CMD_FL
from hil.frames import quantiser, scale
from plant import gamma_tables
from plant.allocation import Allocation, Controller, applied
from plant.battery import BatteryModel, BatteryState
from plant.maps import LossMap, MapSlice
from plant.params import Params

ALL_FRESH = (1 << config.N_RX) - 1
NO_LIMITS = ALL_FRESH & ~(1 << config.RX_LIMITS)
LIMITS_EVERY = BMS_LIMITS.cycle_ms // config.TICK_MS


_demand = quantiser(DRIVER_DEMAND, "Drv_TorqueDemand")
_speed = quantiser(INV_FL_STATUS, "Inv_MotorSpeed")
_vdc = quantiser(BMS_STATUS, "Bms_PackVoltage")
_current = quantiser(BMS_STATUS, "Bms_PackCurrent")
_soc_pct = quantiser(BMS_STATUS, "Bms_Soc")
_power = quantiser(BMS_LIMITS, "BmsLim_DischargePower")
_setpoint_nm = scale(VCU_TRQ_CMD_FL, "TrqCmd_Setpoint")
_INV_RUN = 2


class FixedController:
    """`plant.allocation.Controller` over a firmware VCU with `step(Inputs) -> Outputs`."""

    def __init__(self, vcu, params: Params, name: str = "fixed") -> None:
        self.vcu = vcu
        self.name = name
        self.bms = BatteryModel(params.battery)
        self.driveline = params.driveline
        self.ticks = 0
        self.inputs = Inputs(drv_mode=config.DRV_MODE_DRIVE, drv_ready=1, inv_state=[_INV_RUN] * 4)

    def _step(self, demand_wheel_nm: float, speed_rpm: float, battery: BatteryState) -> Outputs:
        inp = self.inputs
        inp.drv_torque = _demand(demand_wheel_nm)
        inp.inv_speed = [_speed(speed_rpm)] * 4
        inp.bms_voltage = _vdc(battery.v_dc)
        inp.bms_current = _current(battery.current_a)
        inp.bms_soc = _soc_pct(battery.soc * 100.0)
        fresh = NO_LIMITS
        if self.ticks % LIMITS_EVERY == 0:
            inp.lim_discharge_power = _power(self.bms.discharge_limit_w(battery.soc))
            inp.lim_charge_power = _power(self.bms.charge_limit_w(battery.soc))
            fresh = ALL_FRESH
        inp.rx_fresh = fresh
        self.ticks += 1
        out = self.vcu.step(inp)
        inp.inv_torque = list(out.setpoint)
        return out

    def idle(self, battery: BatteryState) -> None:
        self._step(0.0, 0.0, battery)

    def step(self, demand_wheel_nm: float, live: MapSlice, battery: BatteryState) -> Allocation:
        out = self._step(demand_wheel_nm, live.speed_rpm, battery)
        front, rear = out.setpoint[0] * _setpoint_nm, out.setpoint[2] * _setpoint_nm
        return applied(front, rear, out.gamma / 200.0, demand_wheel_nm, self.driveline)


CONTROLLERS = ("float", "fixed", "c")


def calibration_for(params: Params, idle_loss: str, lm: LossMap) -> Calibration:
    """The committed calibration when it was built from these parameters, else a fresh build."""
    if CALIBRATION.source_hash == gamma_tables.source_hash(params, CALIBRATION.fmt, idle_loss):
        return CALIBRATION
    return gamma_tables.build(lm, params, CALIBRATION.fmt, idle_loss)


def make_vcu(kind: str, strategy: str, idle_loss: str, params: Params, lm: LossMap, build_dir: Path):
    """A firmware VCU (`step(Inputs) -> Outputs`): the Python model ("fixed") or the C built in build_dir ("c")."""
    cal = calibration_for(params, idle_loss, lm)
    index = config.STRATEGY_NAMES.index(strategy)
    if kind == "fixed":
        return Vcu(cal, index)
    if kind == "c":
        from hil.ecu_c import CVcu, build_library

        return CVcu(build_library(build_dir, cal), index)
    raise ValueError(f"unknown firmware controller '{kind}' (choose from fixed, c)")


def make_controller(
    kind: str, strategy: str, idle_loss: str, params: Params, lm: LossMap, build_dir: Path
) -> Controller | None:
    """For `simulate`: None (the float reference), the Python firmware, or the C VCU built in build_dir."""
    if kind not in CONTROLLERS:
        raise ValueError(f"unknown controller '{kind}' (choose from {', '.join(CONTROLLERS)})")
    if kind == "float":
        return None
    return FixedController(make_vcu(kind, strategy, idle_loss, params, lm, build_dir), params, name=kind)
