"""A vehicle's wire: each figure the bus must carry against the DBC signal that carries it.

The wire is `dbc/shuttle.dbc` with, per family of signals (torque, demand, voltage, current, power), the
smallest whole multiplier of its steps that carries the vehicle's figures (`scales`, `dbc.scaling`): the finest
step the signal's bits allow; the shuttle's are all 1, its DBC unchanged.  A figure that no multiplier carries,
or one outside the families (the motor's speed, the table axis of the firmware), is refused, naming the signal,
its range and the vehicle's figure (`WireFitError`).  The figures are the ones the bench puts on the bus at their
largest: the motors' torque limits (commands and actual torque), the motors' top
speed, the motors' peak wheel torque (the driver's demand), the pack's highest voltage and current limits
(the BMS), the BMS's largest power limits, and an inverter's DC current at its motor's torque limits over the
loss map (DC power over the node's V_dc, the pack's lowest voltage where the map reaches below it).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from dbc import database
from dbc.scaling import FAMILIES, MULTIPLIER_MAX, Scales
from plant.maps import LossMap, peak_wheel_torque_nm
from plant.params import Params


class WireFitError(ValueError):
    """A vehicle that the DBC's signals cannot carry; one line."""


class Need(NamedTuple):
    message: str
    signal: str
    what: str
    figure: float  # the vehicle's, in the signal's unit


def needs(params: Params, lm: LossMap) -> list[Need]:
    """What the vehicle puts on each signal at its largest (magnitudes)."""
    b = params.battery
    peak_nm = float(max(np.max(lm.motoring_limit_nm), np.max(lm.generating_limit_nm)))
    s, v = np.meshgrid(lm.speed_rpm, lm.v_dc, indexing="ij")
    p_dc = np.maximum(lm.dc_power_w(s, lm.motoring_limit_nm, v), -lm.dc_power_w(s, -lm.generating_limit_nm, v))
    inverter_a = float(np.max(p_dc / np.maximum(v, b.min_voltage_v)))
    wheel_nm = peak_wheel_torque_nm(params, lm)
    current_a = max(b.max_discharge_current_a, b.max_charge_current_a)
    return [
        Need("VCU_TRQ_CMD_FL", "TrqCmd_Setpoint", "the motor's peak torque", peak_nm),
        Need("INV_FL_STATUS", "Inv_TorqueActual", "the motor's peak torque", peak_nm),
        Need("INV_FL_STATUS", "Inv_MotorSpeed", "the motor's top speed", params.motor.max_speed_rpm),
        Need("INV_FL_STATUS", "Inv_DcCurrent", "an inverter's DC current at peak power and the lowest voltage",
             inverter_a),
        Need("DRIVER_DEMAND", "Drv_TorqueDemand", "the motors' peak wheel torque", wheel_nm),
        Need("BMS_STATUS", "Bms_PackVoltage", "the pack's highest voltage", b.max_voltage_v),
        Need("BMS_STATUS", "Bms_PackCurrent", "the pack's largest current limit", current_a),
        Need("BMS_LIMITS", "BmsLim_DischargeCurrent", "the pack's largest current limit", current_a),
        Need("BMS_LIMITS", "BmsLim_DischargePower", "the pack's largest power (highest voltage x current limit)",
             b.max_voltage_v * current_a),
    ]  # fmt: skip


def scales(params: Params, lm: LossMap) -> Scales:
    """The vehicle's wire: per family, the smallest whole multiplier of shuttle.dbc's steps that carries its
    figures; refused at the first figure that none up to MULTIPLIER_MAX carries."""
    db = database()
    wanted = dict.fromkeys(FAMILIES, 1)
    for need in needs(params, lm):
        signal = db.get_message_by_name(need.message).get_signal_by_name(need.signal)
        family = next((f for f, names in FAMILIES.items() if need.signal in names), None)
        most = MULTIPLIER_MAX if family is not None else 1
        if not need.figure <= signal.maximum * most:  # NaN too
            raise WireFitError(
                f"vehicle '{params.name}' does not fit the wire: {need.signal} ({need.message}) carries "
                f"{signal.minimum * most:g}..{signal.maximum * most:g} {signal.unit}"
                f"{' at its coarsest step' if family else ''}, {need.what} is {need.figure:.5g} {signal.unit}"
            )
        if family is not None:
            wanted[family] = max(wanted[family], math.ceil(need.figure / signal.maximum))
    return Scales(**wanted)
