"""Per-motor loss and power maps over (motor speed, torque, V_dc).

The dq solver of `plant.motor` is run once on a grid; simulation and
optimisation then interpolate.  The torque axis is normalised by the torque
limit at each (speed, V_dc) node, tau = T / T_limit in [-1, 1] (generating
below zero), so that every grid node is a feasible operating point and the
interpolation never straddles the limit curve.  Interpolation is trilinear in
(speed, V_dc, tau) with tau computed from the bilinearly interpolated limit.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from plant import cache, motor_map
from plant import motor as dq
from plant.jit import kernel, plain
from plant.motor_map import SPEED_STEP_RPM
from plant.params import DEFAULT, Battery, Driveline, MappedMotor, Motor, Params

F64 = NDArray[np.float64]

TAU_AXIS = np.linspace(-1.0, 1.0, 161)
V_DC_INTERVALS = 12  # at most, over the pack's window
V_DC_STEPS_V = (1.0, 2.0, 2.5, 4.0, 5.0)  # times a power of ten


class MapBuildError(ValueError):
    """A motor whose loss map cannot be built (a node it cannot reach); one line for the user."""


def v_dc_axis(battery: Battery) -> F64:
    """The map's V_dc nodes: from the pack's lowest voltage rounded down to a step to its highest rounded up,
    the step the smallest of 1, 2, 2.5, 4, 5 x 10^k V that takes at most `V_DC_INTERVALS` (the shuttle's 70-112 V:
    68-112 V every 4 V)."""
    lo_v, hi_v = battery.min_voltage_v, battery.max_voltage_v
    decade = 10.0 ** math.floor(math.log10((hi_v - lo_v) / V_DC_INTERVALS))
    for step in (s * decade * k for k in (1.0, 10.0) for s in V_DC_STEPS_V):
        lo, hi = math.floor(lo_v / step) * step, math.ceil(hi_v / step) * step
        if round((hi - lo) / step) <= V_DC_INTERVALS:
            return np.arange(lo, hi + 1e-9 * step, step)
    raise AssertionError("unreachable: 10 x the decade always fits")


@dataclass(frozen=True)
class LossMap:
    speed_rpm: F64  # (S,)
    v_dc: F64  # (V,)
    tau: F64  # (K,)
    motoring_limit_nm: F64  # (S, V), shaft torque
    generating_limit_nm: F64  # (S, V), magnitude
    p_cu_w: F64  # (S, V, K)
    p_fe_w: F64  # (S, V, K)
    inverter_efficiency: float

    # -- limits ------------------------------------------------------------
    def _cell(self, speed_rpm: F64, v_dc: F64) -> tuple[F64, F64, F64, F64]:
        """Lower corner and fractions of the (speed, V_dc) cell; clamped to the grid."""
        step_s, v0, step_v, last_s, last_v, _ = self.arrays.axes
        s = np.clip(speed_rpm / step_s, 0.0, last_s)
        v = np.clip((v_dc - v0) / step_v, 0.0, last_v)
        i, j = np.floor(s).astype(np.intp), np.floor(v).astype(np.intp)
        return i, j, s - i, v - j

    @staticmethod
    def _bilinear(grid: F64, i: F64, j: F64, fs: F64, fv: F64, *k: F64) -> F64:
        """Bilinear in (speed, V_dc) on a (S, V) grid, or at torque index k of a (S, V, K) grid."""
        return (
            grid[(i, j, *k)] * (1 - fs) * (1 - fv)
            + grid[(i + 1, j, *k)] * fs * (1 - fv)
            + grid[(i, j + 1, *k)] * (1 - fs) * fv
            + grid[(i + 1, j + 1, *k)] * fs * fv
        )

    def torque_limits_nm(self, speed_rpm: ArrayLike, v_dc: ArrayLike) -> tuple[F64, F64]:
        """(motoring, generating) shaft-torque limits, both >= 0."""
        i, j, fs, fv = self._cell(np.asarray(speed_rpm, float), np.asarray(v_dc, float))
        return (
            self._bilinear(self.motoring_limit_nm, i, j, fs, fv),
            self._bilinear(self.generating_limit_nm, i, j, fs, fv),
        )

    # -- losses --------------------------------------------------------------
    def _tau_index(self, tau: F64) -> tuple[F64, F64]:
        kf = (np.clip(tau, -1.0, 1.0) - self.tau[0]) / (self.tau[1] - self.tau[0])
        k = np.minimum(np.floor(kf).astype(np.intp), len(self.tau) - 2)
        return k, kf - k

    def losses_w(self, speed_rpm: ArrayLike, torque_nm: ArrayLike, v_dc: ArrayLike) -> tuple[F64, F64]:
        """(copper, iron) loss at each point, trilinear; torque within the limits."""
        speed, torque, vdc = np.broadcast_arrays(
            np.asarray(speed_rpm, float), np.asarray(torque_nm, float), np.asarray(v_dc, float)
        )
        i, j, fs, fv = self._cell(speed, vdc)
        t_mot = self._bilinear(self.motoring_limit_nm, i, j, fs, fv)
        t_gen = self._bilinear(self.generating_limit_nm, i, j, fs, fv)
        k, fk = self._tau_index(np.where(torque >= 0, torque / t_mot, torque / t_gen))
        out = []
        for grid in (self.p_cu_w, self.p_fe_w):
            below = self._bilinear(grid, i, j, fs, fv, k)
            above = self._bilinear(grid, i, j, fs, fv, k + 1)
            out.append(below * (1 - fk) + above * fk)
        return out[0], out[1]

    def dc_power_w(self, speed_rpm: ArrayLike, torque_nm: ArrayLike, v_dc: ArrayLike, idle_paper: bool = False) -> F64:
        """DC-link power of one motor and its inverter (negative when generating).

        With `idle_paper` a motor commanded exactly 0 Nm draws nothing (Eq. 21).
        """
        speed, torque = np.broadcast_arrays(np.asarray(speed_rpm, float), np.asarray(torque_nm, float))
        p_cu, p_fe = self.losses_w(speed, torque, v_dc)
        return _dc_power(torque * speed * (np.pi / 30.0) + p_cu + p_fe, torque, self.inverter_efficiency, idle_paper)

    def at(self, speed_rpm: float, v_dc: float) -> MapSlice:
        """The map at one speed and voltage, as 1-D functions of torque (fast path).

        Bilinear in (speed, V_dc) here, linear in tau in the slice: the same
        trilinear interpolant as `losses_w`.
        """
        t_mot, t_gen, losses = _slice_at(self.plain_arrays, speed_rpm, v_dc)
        return MapSlice(speed_rpm, t_mot, t_gen, losses, self.arrays.axes[5], self.inverter_efficiency)

    @functools.cached_property
    def max_motor_loss_w(self) -> float:
        """The largest copper + iron loss of one motor anywhere on the map."""
        return float(np.max(self.p_cu_w + self.p_fe_w))

    @functools.cached_property
    def plain_arrays(self) -> tuple:
        """`arrays` as a plain tuple (`plant.jit.plain`)."""
        return plain(self.arrays)

    @functools.cached_property
    def arrays(self) -> MapArrays:
        """The map as the kernels take it."""
        step_s = float(self.speed_rpm[1] - self.speed_rpm[0])
        step_v = float(self.v_dc[1] - self.v_dc[0])
        last_s, last_v = len(self.speed_rpm) - 1.000001, len(self.v_dc) - 1.000001
        axes = (step_s, float(self.v_dc[0]), step_v, last_s, last_v, float(self.tau[1] - self.tau[0]))
        # (S-1, V-1, 4, 3K): the four corners of each cell; copper, iron, total loss
        rows = np.concatenate([self.p_cu_w, self.p_fe_w, self.p_cu_w + self.p_fe_w], axis=2)
        corners = np.stack([rows[:-1, :-1], rows[:-1, 1:], rows[1:, :-1], rows[1:, 1:]], axis=2)
        return MapArrays(
            axes, self.motoring_limit_nm, self.generating_limit_nm, np.ascontiguousarray(corners), self.tau,
            self.inverter_efficiency,
        )  # fmt: skip


class MapArrays(NamedTuple):
    """A `LossMap` as the kernels take it."""

    axes: tuple[float, float, float, float, float, float]  # speed step, V_dc start and step, last cells, tau step
    motoring_limit_nm: F64  # (S, V)
    generating_limit_nm: F64  # (S, V)
    corners: F64  # (S-1, V-1, 4, 3K): a cell's corners (i,j) (i,j+1) (i+1,j) (i+1,j+1); copper, iron, total
    tau: F64  # (K,)
    inverter_efficiency: float


class MapSlice(NamedTuple):
    """The loss map at one (speed, V_dc): the same trilinear interpolant as `LossMap`."""

    speed_rpm: float
    motoring_limit_nm: float
    generating_limit_nm: float
    losses: F64  # (3, K): copper, iron, total over the normalised torque axis
    tau_step: float
    inverter_efficiency: float

    def losses_w(self, torque_nm: float) -> tuple[float, float]:
        """(copper, iron) loss at one torque within the limits."""
        return slice_losses_w(self, torque_nm)

    def clip_nm(self, torque_nm: float) -> float:
        """A torque held within [-generating limit, motoring limit] (what the inverter can give)."""
        return clip_nm(self, torque_nm)

    def dc_power_w_scalar(self, torque_nm: float, idle_paper: bool) -> float:
        """DC power of one motor at one torque."""
        return slice_dc_power_w(self, torque_nm, idle_paper)

    def traction_loss_w(self, torque_nm: F64) -> F64:
        """Copper + iron loss at torques in [0, motoring limit], vectorised (the gamma search)."""
        return traction_loss_w(self, np.asarray(torque_nm, dtype=np.float64))


@kernel
def slice_at(m: MapArrays, speed_rpm: float, v_dc: float) -> MapSlice:
    """The map at one (speed, V_dc): bilinear in (speed, V_dc), clamped to the grid."""
    step_s, v0, step_v, last_s, last_v, tau_step = m.axes
    s = min(max(speed_rpm / step_s, 0.0), last_s)
    v = min(max((v_dc - v0) / step_v, 0.0), last_v)
    i, j = int(s), int(v)
    fs, fv = s - i, v - j
    w0, w1, w2, w3 = (1 - fs) * (1 - fv), (1 - fs) * fv, fs * (1 - fv), fs * fv  # (i,j) (i,j+1) (i+1,j) (i+1,j+1)
    mot, gen, c = m.motoring_limit_nm, m.generating_limit_nm, m.corners[i, j]
    t_mot = w0 * mot[i, j] + w1 * mot[i, j + 1] + w2 * mot[i + 1, j] + w3 * mot[i + 1, j + 1]
    t_gen = w0 * gen[i, j] + w1 * gen[i, j + 1] + w2 * gen[i + 1, j] + w3 * gen[i + 1, j + 1]
    losses = (w0 * c[0] + w1 * c[1] + w2 * c[2] + w3 * c[3]).reshape(3, m.tau.shape[0])
    return MapSlice(speed_rpm, t_mot, t_gen, losses, tau_step, m.inverter_efficiency)


@kernel
def _slice_at(m: tuple, speed_rpm: float, v_dc: float) -> tuple[float, float, F64]:
    """`slice_at` from Python: the map plain (`plant.jit.plain`), the slice's limits and losses."""
    sl = slice_at(MapArrays(*m), speed_rpm, v_dc)
    return sl.motoring_limit_nm, sl.generating_limit_nm, sl.losses


@kernel
def slice_losses_w(sl: MapSlice, torque_nm: float) -> tuple[float, float]:
    """(copper, iron) loss of a slice at one torque within its limits: linear in tau."""
    limit = sl.motoring_limit_nm if torque_nm >= 0.0 else sl.generating_limit_nm
    kf = (min(max(torque_nm / limit, -1.0), 1.0) + 1.0) / sl.tau_step
    k = min(int(kf), sl.losses.shape[1] - 2)
    f = kf - k
    cu0, cu1, fe0, fe1 = sl.losses[0, k], sl.losses[0, k + 1], sl.losses[1, k], sl.losses[1, k + 1]
    return cu0 + (cu1 - cu0) * f, fe0 + (fe1 - fe0) * f


@kernel
def clip_nm(sl: MapSlice, torque_nm: float) -> float:
    if torque_nm > sl.motoring_limit_nm:
        return sl.motoring_limit_nm
    return -sl.generating_limit_nm if torque_nm < -sl.generating_limit_nm else torque_nm


@kernel
def inverter_dc_power_w(p_ac_w: float, inverter_efficiency: float) -> float:
    """DC-link power for an AC power: the inverter loses on the way in and on the way back."""
    return p_ac_w / inverter_efficiency if p_ac_w >= 0.0 else p_ac_w * inverter_efficiency


@kernel
def slice_dc_power_w(sl: MapSlice, torque_nm: float, idle_paper: bool) -> float:
    """DC power of one motor at one torque (Eq. 20-21); with `idle_paper` a motor at exactly 0 Nm draws nothing."""
    if idle_paper and torque_nm == 0.0:
        return 0.0
    cu, fe = slice_losses_w(sl, torque_nm)
    return inverter_dc_power_w(torque_nm * sl.speed_rpm * (math.pi / 30.0) + cu + fe, sl.inverter_efficiency)


@kernel
def traction_loss_w(sl: MapSlice, torque_nm: F64) -> F64:
    """Copper + iron loss of a slice at torques in [0, motoring limit], vectorised (the gamma search)."""
    return np.interp(torque_nm, TAU_AXIS * sl.motoring_limit_nm, sl.losses[2])


def _dc_power(p_ac: F64, torque: F64, inverter_efficiency: float, idle_paper: bool) -> F64:
    """`inverter_dc_power_w` over arrays, with the paper's free idle motor."""
    p_dc = np.where(p_ac >= 0.0, p_ac / inverter_efficiency, p_ac * inverter_efficiency)
    return np.where(torque == 0.0, 0.0, p_dc) if idle_paper else p_dc


def build(motor: Motor | MappedMotor, driveline: Driveline, battery: Battery) -> LossMap:
    """Solve the dq model on the grid (vectorised), or interpolate the measured tables (`plant.motor_map`): every
    speed node to the motor's top, every V_dc node of the pack's window; refused if the motor has no torque at
    one of them."""
    speed = np.arange(0.0, motor.max_speed_rpm + 1e-9, SPEED_STEP_RPM)
    v_dc = v_dc_axis(battery)
    if isinstance(motor, MappedMotor):
        return _measured(motor, driveline, battery, speed, v_dc)
    s2, v2 = np.meshgrid(speed, v_dc, indexing="ij")
    t_mot = dq.torque_limit_nm(motor, s2, v2)
    t_gen = dq.torque_limit_nm(motor, s2, v2, generating=True)
    for limit, what in ((t_mot, "motoring"), (t_gen, "generating")):
        if not np.all(limit > 0.0):
            i, j = np.unravel_index(np.argmin(limit), limit.shape)
            raise MapBuildError(
                f"[motor]: no {what} torque at {speed[i]:g} rpm and {v_dc[j]:g} V (the map's node; its top speed "
                "max_speed_rpm is beyond what the motor reaches at the pack's lowest voltage, min_voltage_v)"
            )
    tau = TAU_AXIS[None, None, :]
    torque = np.where(tau >= 0, tau * t_mot[..., None], tau * t_gen[..., None])
    op = dq.solve(motor, s2[..., None], torque, v2[..., None])
    if not np.all(op.feasible):
        raise MapBuildError("[motor]: the dq model cannot solve a node inside its own torque limits")
    return LossMap(
        speed_rpm=speed,
        v_dc=v_dc,
        tau=TAU_AXIS.copy(),
        motoring_limit_nm=t_mot,
        generating_limit_nm=t_gen,
        p_cu_w=op.p_cu_w,
        p_fe_w=op.p_fe_w,
        inverter_efficiency=driveline.inverter_efficiency,
    )


def _save(lm: LossMap, path: Path) -> None:
    with path.open("wb") as f:
        np.savez(f, **{name: getattr(lm, name) for name in _FIELDS})


def _load(path: Path) -> LossMap:
    with np.load(path) as data:
        values = {name: data[name] for name in _FIELDS}
    values["inverter_efficiency"] = float(values["inverter_efficiency"])
    return LossMap(**values)


_FIELDS = ("speed_rpm", "v_dc", "tau", "motoring_limit_nm", "generating_limit_nm", "p_cu_w", "p_fe_w",
           "inverter_efficiency")  # fmt: skip


def _measured(motor: MappedMotor, driveline: Driveline, battery: Battery, speed: F64, v_dc: F64) -> LossMap:
    measured = motor.table.vdc_v
    if len(measured) > 1 and not measured[0] <= battery.min_voltage_v < battery.max_voltage_v <= measured[-1]:
        raise MapBuildError(
            f"[motor]: the map's voltages {measured[0]:g}..{measured[-1]:g} V must span the pack's window "
            f"{battery.min_voltage_v:g}..{battery.max_voltage_v:g} V: nothing is extrapolated"
        )
    t_mot, t_gen, loss = motor_map.limits_and_losses(motor.table, speed, v_dc, TAU_AXIS)
    eta = 1.0 if motor.includes_inverter else driveline.inverter_efficiency
    return LossMap(speed, v_dc.copy(), TAU_AXIS.copy(), t_mot, t_gen, loss, np.zeros_like(loss), eta)


def peak_wheel_torque_nm(params: Params, lm: LossMap) -> float:
    """All motors' largest motoring torque on the map, at the wheels (Eq. 6 through the gear)."""
    dl = params.driveline
    return dl.motors * float(np.max(lm.motoring_limit_nm)) * dl.gear_ratio * dl.gear_efficiency


@functools.lru_cache(maxsize=4)
def default_map(params: Params = DEFAULT) -> LossMap:
    """The vehicle's loss map: from this process's memory, from the disk cache (`plant.cache`), or built."""
    b = params.battery
    inputs = repr((params.motor, params.driveline.inverter_efficiency, b.min_voltage_v, b.max_voltage_v))
    try:
        return cache.cached(
            "maps", f"{cache.key(inputs)}.npz", lambda: build(params.motor, params.driveline, b), _save, _load
        )
    except MapBuildError as exc:
        raise MapBuildError(f"vehicle '{params.name}': {exc}") from None
