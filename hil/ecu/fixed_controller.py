"""The firmware VCU (Python model or compiled C) in the offline closed loop, fed raw signals.

Each step the plant's values become the raw payloads the plant's nodes would
send (`hil.bench.plant_signals`, the HIL's own mapping), filed straight into the
VCU's mailbox (no frame, no E2E); the VCU steps and its setpoints come back in
Nm.  The BMS limits are fresh every 10th step (their 100 ms cycle); the others
every step.  Offline, an inverter reports the last command as its torque and
0 A of DC current (the HIL's inverters report the plant's); with one motor per
axle only FL and RL report (`firmware_model.calib.has_motor`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, NamedTuple

from dbc.scaling import Scales
from firmware_model import config
from firmware_model.calib import Calibration, TableFormat, has_motor
from firmware_model.io import Outputs
from firmware_model.rx_map import Mailbox
from firmware_model.vcu import Vcu
from firmware_model.wire_layout import BMS_LIMITS, BMS_STATUS, DRIVER_DEMAND
from hil.bench import plant_signals as signals
from plant import gamma_tables
from plant.allocation import Allocation, Controller, applied
from plant.battery import BatteryModel, BatteryState
from plant.maps import LossMap, MapSlice
from plant.params import Params


class FixedController:
    """`plant.allocation.Controller` over a firmware VCU with `step(Inputs) -> Outputs`."""

    def __init__(self, vcu, params: Params, scales: Scales, name: str = "fixed") -> None:
        """`scales`: the vehicle's wire (its calibration's `wire_steps`)."""
        self.vcu = vcu
        self.name = name
        self.signals = signals.PlantSignals(scales)
        self.bms = BatteryModel(params.battery)
        self.driveline = params.driveline
        self.ticks = 0
        self.mailbox = Mailbox()
        self.setpoint_nm = [0.0, 0.0, 0.0, 0.0]  # what the inverters report as achieved torque
        self.inverters = [(w, layout) for w, layout in enumerate(signals.INVERTERS)
                          if has_motor(params.driveline.motors_per_axle, w)]  # fmt: skip

    def _step(self, demand_wheel_nm: float, speed_rpm: float, battery: BatteryState) -> Outputs:
        """The frames of one step, as the plant's nodes would send them, filed in the VCU's mailbox."""
        put, plant = self.mailbox.put, self.signals
        put(DRIVER_DEMAND, [0, 0, *plant.driver(demand_wheel_nm)])
        put(BMS_STATUS, [0, 0, *plant.bms_status(battery)])
        if self.ticks % signals.LIMITS_EVERY == 0:
            put(BMS_LIMITS, [0, 0, *plant.bms_limits(self.bms, battery.soc)])
        for w, layout in self.inverters:
            put(layout, [0, 0, *plant.inverter(True, speed_rpm, self.setpoint_nm[w], 0.0)])
        self.ticks += 1
        out = self.vcu.step(self.mailbox.take())
        self.mailbox.clear()
        self.setpoint_nm = [v * plant.setpoint_nm for v in out.setpoint]
        return out

    def idle(self, battery: BatteryState) -> None:
        self._step(0.0, 0.0, battery)

    def step(self, demand_wheel_nm: float, live: MapSlice, battery: BatteryState) -> Allocation:
        out = self._step(demand_wheel_nm, live.speed_rpm, battery)
        front, rear = self.setpoint_nm[0], self.setpoint_nm[2]
        return applied(front, rear, out.gamma * signals.GAMMA_PER_RAW, demand_wheel_nm, self.driveline)


CONTROLLERS = ("float", "fixed", "c")


def calibration_for(
    params: Params, idle_loss: str, lm: LossMap | None, fmt: TableFormat | None = None
) -> Calibration:
    """The vehicle's calibration (`plant.gamma_tables.calibration`: committed, cached or built), in its own table
    format unless `fmt` says another."""
    return gamma_tables.calibration(params, idle_loss, lm, fmt)


FIRMWARES = ("fixed", "c", "pil")  # what a bus node can run: Python model, C on this machine, Cortex-M4 in QEMU


class VcuBuild(NamedTuple):
    """A firmware built once, to make VCUs of any strategy from (picklable: a process pool's workers get it)."""

    kind: str
    cal: Calibration
    artefact: Any = None  # the C library's path ("c"), the `hil.ecu.target_build.Firmware` ("pil")

    def make(self, strategy: str, nv_file: Path | None = None):
        """A VCU of this strategy; `nv_file` the C and PIL ECUs' DTC memory image, kept across runs."""
        index = config.STRATEGY_NAMES.index(strategy)
        if self.kind == "fixed":
            return Vcu(self.cal, index)
        if self.kind == "c":
            from hil.ecu.host_c import CVcu

            return CVcu(self.artefact, index, nv_file)
        from hil.ecu.pil import PilVcu

        return PilVcu(self.artefact, index, nv_file=nv_file)


def build_vcu(kind: str, idle_loss: str, params: Params, lm: LossMap | None) -> VcuBuild:
    """The firmware of this kind for these parameters: the host C library and the Cortex-M4 ELF from their caches
    (`hil.ecu.host_c.cached_library`, `hil.ecu.target_build`), built there on a miss."""
    if kind not in FIRMWARES:
        raise ValueError(f"unknown firmware controller '{kind}' (choose from {', '.join(FIRMWARES)})")
    cal = calibration_for(params, idle_loss, lm)
    if kind == "c":
        from hil.ecu.host_c import cached_library

        return VcuBuild(kind, cal, cached_library(cal))
    if kind == "pil":
        from hil.ecu.target_build import build_firmware

        return VcuBuild(kind, cal, build_firmware(cal))
    return VcuBuild(kind, cal)


def make_vcu(kind: str, strategy: str, idle_loss: str, params: Params, lm: LossMap | None,
             nv_file: Path | None = None):  # fmt: skip
    """A firmware VCU: the Python model ("fixed", `step(Inputs) -> Outputs`), the C built for this machine
    ("c"), or the Cortex-M4 firmware in QEMU ("pil", a bus node only)."""
    return build_vcu(kind, idle_loss, params, lm).make(strategy, nv_file)


def make_controller(kind: str, strategy: str, idle_loss: str, params: Params, lm: LossMap) -> Controller | None:
    """For `simulate`: None (the float reference), the Python firmware, or the C VCU."""
    if kind not in CONTROLLERS:
        raise ValueError(f"unknown controller '{kind}' (choose from {', '.join(CONTROLLERS)})")
    if kind == "float":
        return None
    build = build_vcu(kind, idle_loss, params, lm)
    return FixedController(build.make(strategy), params, Scales(*build.cal.wire_steps), name=kind)
