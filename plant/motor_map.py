"""A motor given by measured tables (a dyno map) instead of dq parameters: read, checked, and made a loss map.

Two CSV files beside the vehicle file:
- the loss map, header `speed_rpm,torque_nm,vdc_v,loss_w` (or `...,efficiency`: mechanical over electrical
  power when motoring, electrical over mechanical when generating; turned into loss_w = |P_mech| (1/eta - 1)
  motoring, |P_mech| (1 - eta) generating; where speed or torque is zero an efficiency gives no loss, so there the
  loss is that of the lowest positive speed, and at zero torque that of the smallest motoring torque: ADVISOR's
  convention), one row per point of a full grid: every speed x torque at every voltage;
- the torque envelope, header `speed_rpm,vdc_v,max_motoring_nm,max_generating_nm` (both positive magnitudes),
  every speed of its grid at every voltage of the loss map.

Interpolation: the envelope is linear in speed; the loss bilinear in (speed, torque) on the measured grid; both
linear in V_dc between the measured voltages.  Outside what was measured nothing is extrapolated: the motor's top
speed must lie within both grids' speeds and the torque envelope within the loss map's torques, or the file is
refused; a map of one voltage holds at every V_dc (then the V_dc-aware strategy is the single-voltage one, and
`vehicle show` says so); a map of several voltages must span the pack's window (min_voltage_v..max_voltage_v),
else refused.  Losses go into the loss map's copper column (the iron column is zero); with `includes_inverter`
the loss is the drive's, DC side, and the loss map's inverter efficiency is 1.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import NamedTuple

import numpy as np

from plant.user_files import RefusedFileError, read_regular

MAX_FILE_BYTES = 64 << 20  # a measured map at 50 rpm x 1 Nm x 10 voltages is a few MB
SPEED_STEP_RPM = 50.0  # the loss maps' speed step (`plant.maps`), here where the vehicle file can check it
LOSS_HEADERS = (["speed_rpm", "torque_nm", "vdc_v", "loss_w"], ["speed_rpm", "torque_nm", "vdc_v", "efficiency"])
ENVELOPE_HEADER = ["speed_rpm", "vdc_v", "max_motoring_nm", "max_generating_nm"]


class MotorMapError(ValueError):
    """A measured motor table that cannot be used; one line naming the file, the line and the rule."""


class MotorTable(NamedTuple):
    """The measured tables on their grids (plain tuples: a vehicle's values are hashable)."""

    speed_rpm: tuple[float, ...]  # the loss map's speeds, increasing
    torque_nm: tuple[float, ...]  # its torques, increasing (generating below zero)
    vdc_v: tuple[float, ...]  # its voltages, increasing (one or more)
    loss_w: tuple[float, ...]  # [voltage][speed][torque], flattened
    envelope_speed_rpm: tuple[float, ...]
    motoring_nm: tuple[float, ...]  # [voltage][envelope speed], flattened
    generating_nm: tuple[float, ...]


def _rows(path: Path, headers: tuple[list[str], ...]) -> tuple[list[str], list[tuple[int, list[float]]]]:
    try:
        data = read_regular(path, MAX_FILE_BYTES, "a motor table")
    except FileNotFoundError:
        raise MotorMapError(f"motor table not found: {path}") from None
    except RefusedFileError as exc:
        raise MotorMapError(f"motor table {path}: {exc}") from None
    except OSError as exc:
        raise MotorMapError(f"cannot read motor table {path}: {exc.strerror}") from None
    if data.startswith(b"\xef\xbb\xbf"):
        raise MotorMapError(f"{path}:1: starts with a byte-order mark (write plain UTF-8)")
    try:
        lines = list(csv.reader(data.decode("utf-8").splitlines()))
    except UnicodeDecodeError as exc:
        raise MotorMapError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    header = [c.strip() for c in lines[0]] if lines else []
    if header not in headers:
        wanted = " or ".join(",".join(h) for h in headers)
        raise MotorMapError(f"{path}:1: the header must be {wanted}, got '{','.join(header)}'")
    rows = []
    for line_no, row in enumerate(lines[1:], start=2):
        if not any(c.strip() for c in row):
            continue
        try:
            values = [float(c) for c in row]
        except ValueError:
            raise MotorMapError(f"{path}:{line_no}: not a number: '{','.join(row)}'") from None
        if len(values) != len(header) or not all(math.isfinite(v) for v in values):
            raise MotorMapError(f"{path}:{line_no}: needs {len(header)} finite numbers, got '{','.join(row)}'")
        rows.append((line_no, values))
    if not rows:
        raise MotorMapError(f"{path}: has no rows")
    return header, rows


def _grid(path: Path, rows: list[tuple[int, list[float]]], axes: int) -> tuple[list[np.ndarray], np.ndarray]:
    """The axes (each increasing) and the values on the full grid they span; a missing or repeated point is
    refused, naming it."""
    coords = np.array([r[1][:axes] for r in rows])
    values = np.array([r[1][axes:] for r in rows])
    grids = [np.unique(coords[:, a]) for a in range(axes)]
    full = np.full((*(len(g) for g in grids), values.shape[1]), np.nan)
    for (line_no, _), point, value in zip(rows, coords, values, strict=True):
        index = tuple(int(np.searchsorted(g, x)) for g, x in zip(grids, point, strict=True))
        if not np.isnan(full[index][0]):
            raise MotorMapError(f"{path}:{line_no}: the point {tuple(point.tolist())} is given twice")
        full[index] = value
    holes = np.argwhere(np.isnan(full[..., 0]))
    if holes.size:
        point = tuple(float(g[i]) for g, i in zip(grids, holes[0], strict=True))
        raise MotorMapError(f"{path}: the grid has a hole: no row for {point} ({len(holes)} points missing)")
    return grids, full


def read(loss_csv: Path, envelope_csv: Path, max_speed_rpm: float) -> MotorTable:
    """Both tables, checked against each other and the motor's top speed."""
    header, rows = _rows(loss_csv, LOSS_HEADERS)
    (speed, torque, vdc), loss = _grid(loss_csv, [(n, [v[0], v[1], v[2], v[3]]) for n, v in rows], 3)
    loss = loss[..., 0]  # (S, T, V)
    if header[-1] == "efficiency":
        loss = _losses_from_efficiency(loss_csv, speed, torque, loss)
    if np.any(loss < 0.0):
        raise MotorMapError(f"{loss_csv}: a loss is negative (or an efficiency above 1)")
    _, env_rows = _rows(envelope_csv, (ENVELOPE_HEADER,))
    (env_speed, env_vdc), env = _grid(envelope_csv, env_rows, 2)
    if not np.array_equal(env_vdc, vdc):
        raise MotorMapError(f"{envelope_csv}: its voltages {env_vdc.tolist()} must be the loss map's {vdc.tolist()}")
    if np.any(env <= 0.0):
        raise MotorMapError(f"{envelope_csv}: the envelope must be above zero both ways at every speed (it crosses)")
    for what, axis in ((loss_csv, speed), (envelope_csv, env_speed)):
        if axis[0] != 0.0 or max_speed_rpm > axis[-1]:
            raise MotorMapError(f"{what}: its speeds {axis[0]:g}..{axis[-1]:g} rpm must cover 0..max_speed_rpm "
                                f"({max_speed_rpm:g} rpm): nothing is extrapolated")  # fmt: skip
    if np.max(env[..., 0]) > torque[-1] or np.max(env[..., 1]) > -torque[0]:
        raise MotorMapError(f"{envelope_csv}: the envelope reaches beyond the loss map's torques "
                            f"{torque[0]:g}..{torque[-1]:g} Nm: nothing is extrapolated")  # fmt: skip
    def floats(values: np.ndarray) -> tuple[float, ...]:
        return tuple(float(x) for x in np.ravel(values))  # Python floats: a vehicle's values print and hash alike

    return MotorTable(
        floats(speed), floats(torque), floats(vdc), floats(np.moveaxis(loss, 2, 0)), floats(env_speed),
        floats(env[..., 0].T), floats(env[..., 1].T),
    )  # fmt: skip


def _losses_from_efficiency(path: Path, speed: np.ndarray, torque: np.ndarray, eta: np.ndarray) -> np.ndarray:
    if np.any(eta <= 0.0) or np.any(eta > 1.0):
        raise MotorMapError(f"{path}: an efficiency is outside (0, 1]")
    moving, motoring = np.flatnonzero(speed > 0.0), np.flatnonzero(torque > 0.0)
    if moving.size == 0 or motoring.size == 0:
        raise MotorMapError(f"{path}: an efficiency map needs a speed above zero and a motoring torque")
    p_mech = np.abs(torque[None, :, None] * speed[:, None, None] * math.pi / 30.0)
    loss = np.where(torque[None, :, None] >= 0.0, p_mech * (1.0 / eta - 1.0), p_mech * (1.0 - eta))
    loss[:, torque == 0.0, :] = loss[:, motoring[:1], :]  # zero torque: the smallest motoring torque's
    loss[speed == 0.0] = loss[moving[0]]  # zero speed: the lowest positive speed's
    return loss


def limits_and_losses(table: MotorTable, speed_rpm: np.ndarray, v_dc: np.ndarray, tau: np.ndarray):
    """(motoring limit, generating limit, loss) on a loss map's grid: (S, V), (S, V), (S, V, K)."""
    vdc = np.array(table.vdc_v)
    nv, ns, nt = len(vdc), len(table.speed_rpm), len(table.torque_nm)
    loss = np.array(table.loss_w).reshape(nv, ns, nt)
    env_speed = np.array(table.envelope_speed_rpm)
    mot = np.array(table.motoring_nm).reshape(nv, -1)
    gen = np.array(table.generating_nm).reshape(nv, -1)
    # linear in V_dc between the measured voltages (one voltage: that one everywhere)
    if nv == 1:
        j0, j1, w = np.zeros(len(v_dc), int), np.zeros(len(v_dc), int), np.zeros(len(v_dc))
    else:
        j0 = np.clip(np.searchsorted(vdc, v_dc, side="right") - 1, 0, nv - 2)
        j1, w = j0 + 1, np.clip((v_dc - vdc[j0]) / (vdc[j0 + 1] - vdc[j0]), 0.0, 1.0)
    t_mot = np.empty((len(speed_rpm), len(v_dc)))
    t_gen = np.empty_like(t_mot)
    out = np.empty((len(speed_rpm), len(v_dc), len(tau)))
    for jv in range(len(v_dc)):
        lo, hi, f = j0[jv], j1[jv], w[jv]

        for limit, curves in ((t_mot, mot), (t_gen, gen)):
            a, b = np.interp(speed_rpm, env_speed, curves[lo]), np.interp(speed_rpm, env_speed, curves[hi])
            limit[:, jv] = (1 - f) * a + f * b
        torque = np.where(tau[None, :] >= 0.0, tau[None, :] * t_mot[:, jv, None], tau[None, :] * t_gen[:, jv, None])
        out[:, jv, :] = (1 - f) * _bilinear(table, loss[lo], speed_rpm, torque) + f * _bilinear(
            table, loss[hi], speed_rpm, torque
        )
    return t_mot, t_gen, out


def _bilinear(table: MotorTable, grid: np.ndarray, speed_rpm: np.ndarray, torque_nm: np.ndarray) -> np.ndarray:
    """Loss at (speed_rpm[i], torque_nm[i, k]) on one voltage's (speed, torque) grid; inside it by `read`."""
    s_axis, t_axis = np.array(table.speed_rpm), np.array(table.torque_nm)
    i = np.clip(np.searchsorted(s_axis, speed_rpm, side="right") - 1, 0, len(s_axis) - 2)
    fs = ((speed_rpm - s_axis[i]) / (s_axis[i + 1] - s_axis[i]))[:, None]
    k = np.clip(np.searchsorted(t_axis, torque_nm, side="right") - 1, 0, len(t_axis) - 2)
    ft = (torque_nm - t_axis[k]) / (t_axis[k + 1] - t_axis[k])
    rows = i[:, None]
    return (grid[rows, k] * (1 - fs) * (1 - ft) + grid[rows + 1, k] * fs * (1 - ft) + grid[rows, k + 1] * (1 - fs) * ft
            + grid[rows + 1, k + 1] * fs * ft)  # fmt: skip
