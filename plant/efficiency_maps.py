"""Efficiency maps (Fig. 5) and gamma_opt maps (Fig. 11) on regular grids."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from plant import motor as dq
from plant.maps import LossMap
from plant.params import Params
from plant.split import gamma_map

F64 = NDArray[np.float64]
MAP_V_DC = (70.0, 75.0, 80.0, 85.0, 90.0, 95.0, 100.0, 105.0)
GAMMA_V_DC = (75.0, 90.0, 105.0)  # Fig. 11 (a)-(c)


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
    p: Params, n_speed: int = 64, n_torque: int = 64, v_dc: tuple[float, ...] = MAP_V_DC
) -> EfficiencyMaps:
    """Solve the dq model at every (speed, torque, V_dc) point at once (motoring)."""
    m = p.motor
    speed = np.linspace(0.0, m.max_speed_rpm, n_speed)
    torque = np.linspace(0.0, 130.0, n_torque)
    vdc = np.asarray(v_dc, float)
    op = dq.solve(m, speed[:, None, None], torque[None, :, None], vdc[None, None, :])
    limit = dq.torque_limit_nm(m, speed[:, None], vdc[None, :])
    return EfficiencyMaps(speed, torque, vdc, op.efficiency, op.p_cu_w, op.p_fe_w, limit)


def gamma_maps(
    p: Params,
    lm: LossMap,
    idle_paper: bool,
    speed_rpm: F64 | None = None,
    demand_wheel_nm: F64 | None = None,
    v_dc: tuple[float, ...] = GAMMA_V_DC,
) -> tuple[F64, F64, F64]:
    """gamma_opt over (V_dc, motor speed, total wheel demand); NaN where the demand exceeds the limit."""
    speed = np.linspace(0.0, p.motor.max_speed_rpm, 89) if speed_rpm is None else speed_rpm
    demand = np.linspace(50.0, 5400.0, 108) if demand_wheel_nm is None else demand_wheel_nm
    to_shaft = 1.0 / (p.driveline.gear_ratio * p.driveline.gear_efficiency)
    out = np.empty((len(v_dc), len(speed), len(demand)))
    for i, v in enumerate(v_dc):
        out[i] = gamma_map(lm, speed, demand * to_shaft, v, idle_paper)
        limit, _ = lm.torque_limits_nm(speed, v)
        out[i][demand[None, :] * to_shaft > 4.0 * limit[:, None] * (1 + 1e-9)] = np.nan
    return speed, demand, out
