"""IPMSM steady-state dq model with core-loss resistance (Eq. 10-16).

Minimum-current control: on the torque hyperbola of Eq. 10 the d-axis current
is the one of least input current (MTPA) unless the terminal voltage of Eq. 12
exceeds the limit of Eq. 13, in which case it is driven negative until the
voltage equals the limit (flux weakening).  A point whose input current would
exceed the current limit is infeasible.  Everything is vectorised over numpy
arrays that broadcast against each other.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from plant.params import Motor

F64 = NDArray[np.float64]
_GOLDEN = 0.5 * (np.sqrt(5.0) - 1.0)
_ITERATIONS = 36  # golden section and bisection: 300 A * 0.618^36 < 1e-5 A


@dataclass(frozen=True)
class OperatingPoint:
    """One solved operating point per array element (NaN where infeasible)."""

    feasible: NDArray[np.bool_]
    i_d_a: F64  # input currents i_d = i_od + i_cd (Fig. 6)
    i_q_a: F64
    v_d_v: F64  # terminal voltages (Eq. 12)
    v_q_v: F64
    p_mech_w: F64  # T * omega_m
    p_cu_w: F64  # Eq. 14, 3/2 * Ra * (i_d^2 + i_q^2)
    p_fe_w: F64  # Eq. 15, 3/2 * v_o^2 / Rc
    p_elec_w: F64  # AC input 3/2 * (v_d i_d + v_q i_q) = p_mech + p_cu + p_fe

    @property
    def current_a(self) -> F64:
        return np.hypot(self.i_d_a, self.i_q_a)

    @property
    def voltage_v(self) -> F64:
        return np.hypot(self.v_d_v, self.v_q_v)

    @property
    def efficiency(self) -> F64:
        """Eq. 16, for motoring and generating (output over input, by magnitude)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            motoring = self.p_mech_w / self.p_elec_w
            generating = self.p_elec_w / self.p_mech_w
        return np.where(self.p_mech_w >= 0.0, motoring, generating)


class _Circuit:
    """Eq. 10-12 along the torque curve, parametrised by i_od."""

    def __init__(self, m: Motor, omega_e: F64, torque_nm: F64) -> None:
        self.m = m
        self.omega_e = omega_e
        self.torque_nm = torque_nm
        self.k_t = 1.5 * m.pole_pairs  # 3/4 * N_p of Eq. 10

    def currents(self, i_od: F64) -> tuple[F64, F64, F64, F64]:
        m = self.m
        i_oq = self.torque_nm / (self.k_t * (m.psi_a_wb + (m.ld_h - m.lq_h) * i_od))  # Eq. 10
        v_od = -self.omega_e * m.lq_h * i_oq  # Eq. 11
        v_oq = self.omega_e * (m.ld_h * i_od + m.psi_a_wb)
        i_d = i_od + v_od / m.rc_ohm  # core-loss branch, Fig. 6
        i_q = i_oq + v_oq / m.rc_ohm
        return i_d, i_q, v_od, v_oq

    def current_sq(self, i_od: F64) -> F64:
        i_d, i_q, _, _ = self.currents(i_od)
        return i_d * i_d + i_q * i_q

    def voltage_sq(self, i_od: F64) -> F64:
        i_d, i_q, v_od, v_oq = self.currents(i_od)
        v_d = self.m.ra_ohm * i_d + v_od  # Eq. 12
        v_q = self.m.ra_ohm * i_q + v_oq
        return v_d * v_d + v_q * v_q


def _golden_min(f, lo: F64, hi: F64) -> F64:
    """Vectorised golden-section search for the minimum of a unimodal f."""
    a, b = lo.copy(), hi.copy()
    c = b - _GOLDEN * (b - a)
    d = a + _GOLDEN * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(_ITERATIONS):
        left = fc < fd  # minimum in [a, d]: d <- c, new c; else c <- d, new d
        a = np.where(left, a, c)
        b = np.where(left, d, b)
        keep = np.where(left, c, d)
        f_keep = np.where(left, fc, fd)
        new = np.where(left, b - _GOLDEN * (b - a), a + _GOLDEN * (b - a))
        f_new = f(new)
        c = np.where(left, new, keep)
        d = np.where(left, keep, new)
        fc = np.where(left, f_new, f_keep)
        fd = np.where(left, f_keep, f_new)
    return 0.5 * (a + b)


def _bisect_decreasing(f, lo: F64, hi: F64) -> F64:
    """Largest x in [lo, hi] with f(x) <= 0 where f rises from lo to hi."""
    a, b = lo.copy(), hi.copy()
    for _ in range(_ITERATIONS):
        mid = 0.5 * (a + b)
        ok = f(mid) <= 0.0
        a = np.where(ok, mid, a)
        b = np.where(ok, b, mid)
    return a


def _mtpa_i_od(m: Motor, circuit: _Circuit) -> F64:
    """d-axis current of least input current on the torque curve (MTPA)."""
    # i_od runs from 0 down to -psi_a/Ld, where the magnet flux is cancelled;
    # below that the voltage rises again and no controller goes there.
    lo = np.full(circuit.torque_nm.shape, -m.psi_a_wb / m.ld_h)
    return _golden_min(circuit.current_sq, lo, np.zeros_like(lo))


def _circuit(m: Motor, speed_rpm: ArrayLike, torque_nm: ArrayLike, v_dc: ArrayLike) -> tuple[_Circuit, F64, F64]:
    speed, torque, vdc = np.broadcast_arrays(
        np.asarray(speed_rpm, float), np.asarray(torque_nm, float), np.asarray(v_dc, float)
    )
    omega_m = speed * (np.pi / 30.0)
    return _Circuit(m, m.pole_pairs * omega_m, torque), omega_m, vdc


def mtpa_voltage_v(m: Motor, speed_rpm: ArrayLike, torque_nm: ArrayLike) -> F64:
    """Terminal voltage |v_dq| of the MTPA point, ignoring the voltage limit."""
    circuit, _, _ = _circuit(m, speed_rpm, torque_nm, 0.0)
    return np.sqrt(circuit.voltage_sq(_mtpa_i_od(m, circuit)))


def solve(m: Motor, speed_rpm: ArrayLike, torque_nm: ArrayLike, v_dc: ArrayLike) -> OperatingPoint:
    """Minimum-current operating point at motor speed, shaft torque and DC-link voltage."""
    circuit, omega_m, vdc = _circuit(m, speed_rpm, torque_nm, v_dc)
    torque = circuit.torque_nm
    v_lim_sq = m.voltage_limit_v(vdc) ** 2
    lo = np.full(torque.shape, -m.psi_a_wb / m.ld_h)
    i_od = _mtpa_i_od(m, circuit)
    over_voltage = circuit.voltage_sq(i_od) > v_lim_sq
    if np.any(over_voltage):
        fw = _bisect_decreasing(lambda x: circuit.voltage_sq(x) - v_lim_sq, lo, i_od)
        i_od = np.where(over_voltage, fw, i_od)
    i_d, i_q, v_od, v_oq = circuit.currents(i_od)
    v_d = m.ra_ohm * i_d + v_od
    v_q = m.ra_ohm * i_q + v_oq
    feasible = (v_d * v_d + v_q * v_q <= v_lim_sq * (1.0 + 1e-9)) & (i_d * i_d + i_q * i_q <= m.current_limit_a**2)
    p_mech = torque * omega_m
    p_cu = 1.5 * m.ra_ohm * (i_d * i_d + i_q * i_q)
    p_fe = 1.5 * (v_od * v_od + v_oq * v_oq) / m.rc_ohm
    p_elec = 1.5 * (v_d * i_d + v_q * i_q)
    nan = np.where(feasible, 1.0, np.nan)
    return OperatingPoint(
        feasible=feasible,
        i_d_a=i_d * nan,
        i_q_a=i_q * nan,
        v_d_v=v_d * nan,
        v_q_v=v_q * nan,
        p_mech_w=p_mech * nan,
        p_cu_w=p_cu * nan,
        p_fe_w=p_fe * nan,
        p_elec_w=p_elec * nan,
    )


def torque_limit_nm(m: Motor, speed_rpm: ArrayLike, v_dc: ArrayLike, generating: bool = False) -> F64:
    """Largest feasible |torque| at each speed and DC-link voltage (bisection on T)."""
    speed, vdc = np.broadcast_arrays(np.asarray(speed_rpm, float), np.asarray(v_dc, float))
    sign = -1.0 if generating else 1.0
    lo = np.zeros(speed.shape)
    # Eq. 10 at the current limit with no reluctance torque bounds it from above
    hi = np.full(speed.shape, 2.0 * 1.5 * m.pole_pairs * m.psi_a_wb * m.current_limit_a)
    for _ in range(_ITERATIONS):
        mid = 0.5 * (lo + hi)
        ok = solve(m, speed, sign * mid, vdc).feasible
        lo = np.where(ok, mid, lo)
        hi = np.where(ok, hi, mid)
    return lo


def base_speed_rpm(m: Motor, torque_nm: float, v_dc: float) -> float:
    """Speed at which the MTPA voltage reaches the limit of Eq. 13 for a torque (bisection)."""
    lo, hi = 1.0, 2.0 * m.max_speed_rpm
    v_lim = m.voltage_limit_v(v_dc)
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        if mtpa_voltage_v(m, mid, torque_nm) <= v_lim:
            lo = mid
        else:
            hi = mid
    return lo
