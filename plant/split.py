"""Front/rear torque split: the gamma_opt search (Eq. 17-24) and the strategies.

gamma is the front axle's share of the total traction torque (Eq. 21), which
its motors (one or two per axle, `Driveline.motors_per_axle`) share equally.
With identical motors on both axles, gamma and 1 - gamma cost the same, so the
search runs over [0, 0.5]: the rear axle, which gains normal load when
accelerating, takes the larger share.  A vehicle with one driven axle has no
split to choose: every strategy refuses it (`require_split`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from plant.jit import kernel
from plant.maps import LossMap, MapSlice, traction_loss_w
from plant.params import Driveline, Params

F64 = NDArray[np.float64]
GAMMA_STEP = 0.01
N_GAMMA = 51
GAMMAS = np.linspace(0.0, 0.5, N_GAMMA)  # the gamma array of Eq. 24
_AXLE_SHARES = np.concatenate([GAMMAS, 1.0 - GAMMAS])  # each axle's share: front, then rear
STRATEGIES = ("uniform", "vnorm", "vdclink")
IDLE_LOSS = ("paper", "physical")


@kernel
def optimal_gamma(
    sl: MapSlice, demand_nm: float, motors_per_axle: int, idle_paper: bool, tie_rel: float = 0.0
) -> tuple[float, float]:
    """Eq. 24: the gamma of least DC power for a total motor-torque demand.

    `demand_nm` is the traction torque summed over the motor shafts (>= 0), `motors_per_axle` on each of the
    two axles.  Returns (gamma, DC power of the motors at that gamma).  Splits that would ask a rear motor for
    more than its limit are excluded; a demand above all motors' limit is evaluated at the limit.  With `tie_rel`
    > 0 a cost within that share of the least counts as a tie, won by the lowest gamma: where
    the loss is flat over gamma, the last bit of a loss (which differs between
    CPUs and libraries) then cannot move the choice (the committed tables use it).
    """
    limit = sl.motoring_limit_nm
    demand = min(demand_nm, 2.0 * motors_per_axle * limit)
    if not demand > 0.0:
        return 0.5, 0.0
    # Eq. 20-21 per motor: P = (T*omega + loss(T)) / eta_inv.  A front and a rear
    # motor always carry demand / motors_per_axle between them, so the mechanical
    # part is the same for every gamma and the argmin is over the losses alone.
    loss = traction_loss_w(sl, _AXLE_SHARES * demand / motors_per_axle)
    if idle_paper:
        loss[0] = 0.0  # gamma = 0: the front motors are commanded 0 Nm and draw nothing
    cost = loss[:N_GAMMA] + loss[N_GAMMA:]
    # each rear motor carries (1 - gamma) * demand / motors_per_axle <= limit
    first = max(0, math.ceil((1.0 - motors_per_axle * limit / demand) / GAMMA_STEP - 1e-9))
    best = first + np.argmin(cost[first:])
    if tie_rel > 0.0:
        best = first + np.argmax(cost[first:] <= cost[best] * (1.0 + tie_rel))
    mech_w = demand / motors_per_axle * sl.speed_rpm * (math.pi / 30.0)
    return GAMMAS[best], motors_per_axle * (mech_w + cost[best]) / sl.inverter_efficiency


def gamma_map(
    lm: LossMap, speed_rpm: F64, demand_nm: F64, v_dc: float, motors_per_axle: int, idle_paper: bool
) -> F64:
    """gamma_opt over a (speed, total motor demand) grid at one V_dc (Fig. 11)."""
    out = np.empty((len(speed_rpm), len(demand_nm)))
    for i, s in enumerate(speed_rpm):
        sl = lm.at(float(s), v_dc)
        out[i] = [optimal_gamma(sl, float(d), motors_per_axle, idle_paper)[0] for d in demand_nm]
    return out


class Strategy(NamedTuple):
    """How the float controller picks gamma (`plant.allocation`): 0.5 (uniform), or gamma_opt from the map at
    the live V_dc (`fixed_v_dc` NaN) or at a fixed voltage (V_norm)."""

    name: str
    optimised: bool
    fixed_v_dc: float


def require_split(driveline: Driveline, vehicle: str) -> None:
    """A split strategy needs a motor on each axle: one driven axle is refused with one line."""
    if driveline.driven_axles != "both":
        raise ValueError(
            f"vehicle {vehicle} drives its {driveline.driven_axles} axle only: there is no front/rear split for "
            f"the strategies ({', '.join(STRATEGIES)}) to choose"
        )


def make_strategy(name: str, idle_loss: str, params: Params) -> Strategy:
    """The strategy of that name for the vehicle; vnorm's map at the pack's nominal voltage (Section 4.2)."""
    require_split(params.driveline, params.name)
    v_norm_v = params.battery.nominal_voltage_v
    if idle_loss not in IDLE_LOSS:
        raise ValueError(f"unknown idle-loss convention '{idle_loss}' (choose from {', '.join(IDLE_LOSS)})")
    if name == "uniform":
        return Strategy(name, False, math.nan)
    if name == "vnorm":
        return Strategy(name, True, v_norm_v)
    if name == "vdclink":
        return Strategy(name, True, math.nan)
    raise ValueError(f"unknown strategy '{name}' (choose from {', '.join(STRATEGIES)}, all)")


def split_loss_w(sl: MapSlice, demand_nm: float, gamma: float, motors_per_axle: int, idle_paper: bool) -> float:
    """Copper + iron loss of the motors at one gamma, the rear held to its limit as the controllers do."""
    limit = sl.motoring_limit_nm
    demand = min(demand_nm, 2.0 * motors_per_axle * limit)
    rear = min((1.0 - gamma) * demand / motors_per_axle, limit)
    front = demand / motors_per_axle - rear
    loss = sl.traction_loss_w(np.array([front, rear]))
    if idle_paper:
        loss[np.array([front, rear]) == 0.0] = 0.0
    return motors_per_axle * float(loss.sum())
