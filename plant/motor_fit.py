"""Fit of the IPMSM parameters to the paper's statements (Section 3, Table 5).

The paper gives no psi_a, Ld, Lq (they came from FEM), only what the motor does:
at 25 Nm the voltage limit is reached at 1000 rpm with V_dc = 75 V and at
1450 rpm with 105 V (Section 3); the rated (peak) torque is 125 Nm (Table 5);
the unit peak power is 15.1 kW (Table 4).  Ld, Lq, Ra and Rc are held; psi_a and the current limit are fitted by
Gauss-Newton least squares on the four relative errors, with a
finite-difference Jacobian.  The inductances are held because the two base
speeds are nearly collinear in psi_a and L (both scale the flux linkage;
their ratio 1.45 against the voltage ratio 1.40 would need a larger resistive
drop than 15 mOhm gives): freeing L makes the problem ill-conditioned and
moves L by 40 % for a 2 % better fit.  The residuals are reported, not hidden.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from plant import motor as dq
from plant.params import Motor

TORQUE_FOR_BASE_NM = 25.0
BASE_TARGETS = ((75.0, 1000.0), (105.0, 1450.0))  # (V_dc, rpm), Section 3
PEAK_TORQUE_TARGET_NM = 125.0  # Table 5 at the nominal 90 V
PEAK_POWER_TARGET_KW = 15.1  # Table 4
V_NOMINAL = 90.0


@dataclass(frozen=True)
class FitReport:
    motor: Motor
    base_speed_rpm: tuple[float, float]
    peak_torque_nm: float
    peak_power_kw: float
    iterations: int

    def as_json(self) -> dict[str, object]:
        m = self.motor
        return {
            "psi_a_wb": m.psi_a_wb,
            "ld_h": m.ld_h,
            "lq_h": m.lq_h,
            "ra_ohm": m.ra_ohm,
            "rc_ohm": m.rc_ohm,
            "current_limit_a": m.current_limit_a,
            "iterations": self.iterations,
            "statements": [
                {"statement": name, "paper": paper, "model": model} for name, paper, model in self._statements()
            ],
        }

    def _statements(self) -> list[tuple[str, float, float]]:
        rows = [
            (f"base speed at 25 Nm, {v:.0f} V (rpm)", target, got)
            for (v, target), got in zip(BASE_TARGETS, self.base_speed_rpm, strict=False)
        ]
        rows.append(("peak torque at 90 V (Nm)", PEAK_TORQUE_TARGET_NM, self.peak_torque_nm))
        rows.append(("peak power at 90 V (kW)", PEAK_POWER_TARGET_KW, self.peak_power_kw))
        return rows

    def lines(self) -> list[str]:
        m = self.motor
        out = [
            f"fitted in {self.iterations} Gauss-Newton iterations (Ld, Lq, Ra, Rc held)",
            f"  psi_a {m.psi_a_wb:.4f} Wb  Ld {m.ld_h * 1e3:.3f} mH  Lq {m.lq_h * 1e3:.3f} mH"
            f"  Ra {m.ra_ohm * 1e3:.1f} mOhm  Rc {m.rc_ohm:.1f} Ohm  current limit {m.current_limit_a:.1f} A",
            f"{'statement':<36}{'paper':>10}{'model':>10}{'error':>9}",
        ]
        for name, paper, model in self._statements():
            out.append(f"{name:<36}{paper:>10.1f}{model:>10.1f}{100 * (model / paper - 1):>8.1f}%")
        return out


def peak_power_kw(m: Motor, v_dc: float) -> float:
    speed = np.linspace(100.0, m.max_speed_rpm, 300)
    return float(np.max(dq.torque_limit_nm(m, speed, v_dc) * speed * np.pi / 30.0) / 1e3)


def evaluate(m: Motor) -> FitReport:
    base = tuple(dq.base_speed_rpm(m, TORQUE_FOR_BASE_NM, v) for v, _ in BASE_TARGETS)
    peak = float(dq.torque_limit_nm(m, np.array([10.0]), V_NOMINAL)[0])
    return FitReport(m, (base[0], base[1]), peak, peak_power_kw(m, V_NOMINAL), 0)


def _with(m: Motor, x: np.ndarray) -> Motor:
    psi, i_max = x
    return dataclasses.replace(m, psi_a_wb=float(psi), current_limit_a=float(i_max))


def _residual(m: Motor) -> np.ndarray:
    res = [dq.base_speed_rpm(m, TORQUE_FOR_BASE_NM, v) / rpm - 1.0 for v, rpm in BASE_TARGETS]
    peak = float(dq.torque_limit_nm(m, np.array([10.0]), V_NOMINAL)[0])
    res.append(peak / PEAK_TORQUE_TARGET_NM - 1.0)
    res.append(peak_power_kw(m, V_NOMINAL) / PEAK_POWER_TARGET_KW - 1.0)
    return np.array(res)


def fit(start: Motor, max_iterations: int = 12, tol: float = 1e-5) -> FitReport:
    """Gauss-Newton on (psi_a, current limit)."""
    x = np.array([start.psi_a_wb, start.current_limit_a])
    m = start
    cost = float("inf")
    iterations = 0
    for _ in range(max_iterations):
        r = _residual(m)
        new_cost = float(r @ r)
        if cost - new_cost < tol * tol:
            break
        cost = new_cost
        iterations += 1
        jac = np.empty((4, 2))
        for j in range(2):
            step = np.zeros(2)
            step[j] = 1e-4 * x[j]
            jac[:, j] = (_residual(_with(m, x + step)) - r) / step[j]
        x = x - np.linalg.lstsq(jac, r, rcond=None)[0]
        m = _with(m, x)
    report = evaluate(m)
    return dataclasses.replace(report, iterations=iterations)
