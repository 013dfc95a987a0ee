"""Efficiency maps (Fig. 5) and gamma_opt maps (Fig. 11) on regular grids.

Their voltages are fractions of the pack's nominal voltage V_norm, clipped to its window: the paper's 75, 90 and
105 V of Fig. 11 are 5/6, 1 and 7/6 of 90 V, and the efficiency maps' 70-105 V every 5 V are 14/18..21/18 of it.
The torque axis reaches the motor's peak rounded up to 10 Nm (130 Nm for the paper's), the demand axis the
motors' peak wheel torque rounded down to 100 Nm (5400 Nm), in 108 steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from plant import motor as dq
from plant.maps import LossMap, default_map, peak_wheel_torque_nm
from plant.params import Battery, MappedMotor, Params
from plant.split import gamma_map

F64 = NDArray[np.float64]
MAP_V_DC_18THS = (14, 15, 16, 17, 18, 19, 20, 21)  # of V_norm
GAMMA_V_DC_6THS = (5, 6, 7)  # of V_norm, Fig. 11 (a)-(c)
DEMAND_STEPS = 108


def _of_nominal(b: Battery, parts: tuple[int, ...], whole: int) -> tuple[float, ...]:
    return tuple(min(max(b.nominal_voltage_v * k / whole, b.min_voltage_v), b.max_voltage_v) for k in parts)


def map_voltages(b: Battery) -> tuple[float, ...]:
    """The efficiency maps' V_dc (Fig. 5)."""
    return _of_nominal(b, MAP_V_DC_18THS, 18)


def gamma_voltages(b: Battery) -> tuple[float, ...]:
    """The gamma_opt maps' V_dc (Fig. 11 (a)-(c))."""
    return _of_nominal(b, GAMMA_V_DC_6THS, 6)


def peak_motor_torque_nm(p: Params) -> float:
    """The motor's largest motoring torque on its loss map (at standstill: Eq. 10 at the current limit, MTPA)."""
    return float(np.max(default_map(p).motoring_limit_nm))


@dataclass(frozen=True)
class EfficiencyMaps:
    speed_rpm: F64  # (S,)
    torque_nm: F64  # (T,)
    v_dc: F64  # (V,)
    efficiency: F64  # (S, T, V), Eq. 16 of the motor alone; NaN beyond the limits
    p_cu_w: F64
    p_fe_w: F64
    torque_limit_nm: F64  # (S, V)


def efficiency_maps(
    p: Params, n_speed: int = 64, n_torque: int = 64, v_dc: tuple[float, ...] | None = None
) -> EfficiencyMaps:
    """Solve the dq model at every (speed, torque, V_dc) point at once (motoring); a measured motor's from its
    loss map (`plant.motor_map`: the drive's efficiency when its map includes the inverter)."""
    m = p.motor
    speed = np.linspace(0.0, m.max_speed_rpm, n_speed)
    torque = np.linspace(0.0, 10.0 * math.ceil(peak_motor_torque_nm(p) / 10.0), n_torque)
    vdc = np.asarray(map_voltages(p.battery) if v_dc is None else v_dc, float)
    if isinstance(m, MappedMotor):
        return _measured(default_map(p), speed, torque, vdc)
    op = dq.solve(m, speed[:, None, None], torque[None, :, None], vdc[None, None, :])
    limit = dq.torque_limit_nm(m, speed[:, None], vdc[None, :])
    return EfficiencyMaps(speed, torque, vdc, op.efficiency, op.p_cu_w, op.p_fe_w, limit)


def _measured(lm: LossMap, speed: F64, torque: F64, vdc: F64) -> EfficiencyMaps:
    s, t, v = np.meshgrid(speed, torque, vdc, indexing="ij")
    limit = lm.torque_limits_nm(speed[:, None], vdc[None, :])[0]
    inside = t <= limit[:, None, :]
    p_cu, p_fe = lm.losses_w(s, np.minimum(t, limit[:, None, :]), v)
    p_mech = t * s * math.pi / 30.0
    with np.errstate(invalid="ignore", divide="ignore"):
        eta = np.where(inside & (p_mech > 0.0), p_mech / (p_mech + p_cu + p_fe), np.nan)
    return EfficiencyMaps(speed, torque, vdc, eta, np.where(inside, p_cu, np.nan), np.where(inside, p_fe, np.nan),
                          limit)  # fmt: skip


def gamma_maps(
    p: Params,
    lm: LossMap,
    idle_paper: bool,
    speed_rpm: F64 | None = None,
    demand_wheel_nm: F64 | None = None,
    v_dc: tuple[float, ...] | None = None,
) -> tuple[F64, F64, F64]:
    """gamma_opt over (V_dc, motor speed, total wheel demand); NaN where the demand exceeds the limit."""
    v_dc = gamma_voltages(p.battery) if v_dc is None else v_dc
    speed = np.linspace(0.0, p.motor.max_speed_rpm, 89) if speed_rpm is None else speed_rpm
    to_shaft = 1.0 / (p.driveline.gear_ratio * p.driveline.gear_efficiency)
    if demand_wheel_nm is None:
        top = 100.0 * math.floor(peak_wheel_torque_nm(p, lm) / 100.0)
        demand = np.linspace(top / DEMAND_STEPS, top, DEMAND_STEPS)
    else:
        demand = demand_wheel_nm
    out = np.empty((len(v_dc), len(speed), len(demand)))
    for i, v in enumerate(v_dc):
        out[i] = gamma_map(lm, speed, demand * to_shaft, v, p.driveline.motors_per_axle, idle_paper)
        limit, _ = lm.torque_limits_nm(speed, v)
        out[i][demand[None, :] * to_shaft > p.driveline.motors * limit[:, None] * (1 + 1e-9)] = np.nan
    return speed, demand, out
