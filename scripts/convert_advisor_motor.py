"""Convert an ADVISOR 2003 motor/controller file (`MC_*.m`) into the two CSVs of a measured motor
(`plant.motor_map`): the loss map and the torque envelope.  Run once; scipy or MATLAB not needed (the `.m` is read
as text: its literal arrays and the few expressions ADVISOR's PM files use).

What ADVISOR's own script does with the tables, and what this one writes (MC_PM25.m, lines 51-108):
- `mc_eff_map` is motor+controller efficiency over `mc_map_spd` (rad/s) x `mc_map_trq` (Nm, >= 0); the loss is
  (1/eta - 1) x T omega where T, omega > 0, symmetric about zero torque (generating loses what motoring loses at
  the same |T|), at zero torque the loss at the lowest positive torque, at zero speed the loss at the lowest
  positive speed (its lines 66-82).  This script writes that loss, loss_w, on the full grid, torques from
  -max to +max;
- the envelope is `mc_max_trq` times `mc_overtrq_factor` (ADVISOR's simulation multiplies the continuous curve by
  it: the peak it enforces), the same magnitude generating (`mc_max_gen_trq = -mc_max_trq`, "estimate"); where
  the file states the peak curve and derives the factor from it (MC_PM100_UQM.m lines 86-91:
  `mc_overtrq_factor = mean(mc_max_trq./mc_max_cont_trq)`, then `mc_max_trq = mc_max_trq/mc_overtrq_factor`),
  the factor multiplies back what it divided, and the stated peak curve is the envelope;
- the voltage: the one the file's notes state (`--vdc`, required: ADVISOR keeps it in prose only).

usage: python scripts/convert_advisor_motor.py MC_PM25.m --vdc 130 --out-prefix plant/data/vehicles/mc_pm25
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from pathlib import Path

import numpy as np

NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"


class ConvertError(ValueError):
    """The .m file lacks what the conversion needs; one line."""


def _statement(text: str, name: str) -> str:
    """The right-hand side of the first `name=...;` (continuations and comments removed)."""
    body = re.sub(r"%[^\n]*", "", text).replace("...", " ")
    # up to the first ; outside brackets (inside, a ; ends a row)
    match = re.search(rf"^\s*{name}\s*=\s*((?:\[[^\]]*\]|[^;\[])*?);", body, re.MULTILINE)
    if match is None:
        raise ConvertError(f"no assignment to {name}")
    return match.group(1)


def _matrix(text: str, name: str) -> np.ndarray:
    """A literal array, with an optional scalar factor before it (`0.01*[...]`), transposed or not (`]'`), and an
    optional factor or divisor after it (`*(2*pi/60)`, `/100`)."""
    rhs = _statement(text, name).strip()
    match = re.fullmatch(
        rf"(?:({NUMBER})\s*\*\s*)?\[(.*)\]\s*(')?\s*([*/]\s*\(?[\d.*/ pi]+\)?)?", rhs, re.DOTALL
    )
    if match is None:
        raise ConvertError(f"{name} is not a literal array: {rhs[:60]!r}")
    rows = [r for r in re.split(r"[;\n]", match.group(2)) if r.strip()]
    values = np.array([[float(x) for x in re.findall(NUMBER, row)] for row in rows])
    if match.group(3):
        values = values.T
    factor = float(match.group(1)) if match.group(1) else 1.0
    if match.group(4):
        after = _scalar(match.group(4)[1:].strip())
        factor = factor / after if match.group(4).startswith("/") else factor * after
    return values * factor


def _scalar(expression: str) -> float:
    """A product or quotient of numbers and pi, as ADVISOR writes them (`30/25`, `(2*pi)/60`)."""
    if not re.fullmatch(r"[\d.*/() pi]+", expression) or "/(" in expression.replace(" ", ""):
        raise ConvertError(f"not a plain product or quotient: {expression!r}")
    tokens = re.findall(rf"pi|{NUMBER}|[*/]", expression.replace("(", "").replace(")", ""))
    value, op = 1.0, "*"
    for token in tokens:
        if token in "*/":
            op = token
            continue
        x = math.pi if token == "pi" else float(token)
        value = value * x if op == "*" else value / x
    return value


def _overtorque(text: str) -> float:
    """What the first `mc_max_trq` literal is multiplied by to give the enforced peak."""
    factor = _statement(text, "mc_overtrq_factor").replace(" ", "")
    if factor == "mean(mc_max_trq./mc_max_cont_trq)":  # derived from the peak curve, which is then divided by it
        if not re.search(r"^\s*mc_max_trq\s*=\s*mc_max_trq\s*/\s*mc_overtrq_factor\s*;", text, re.MULTILINE):
            raise ConvertError("mc_overtrq_factor is derived from mc_max_trq, which is not then divided by it")
        return 1.0
    return _scalar(factor)


def convert(text: str, vdc_v: float) -> tuple[str, str]:
    """(loss map CSV, envelope CSV)."""
    speed_rpm = _matrix(text, "mc_map_spd").ravel() * 30.0 / math.pi
    torque = _matrix(text, "mc_map_trq").ravel()
    eta = _matrix(text, "mc_eff_map")
    max_trq = _matrix(text, "mc_max_trq").ravel() * _overtorque(text)
    if eta.shape != (len(speed_rpm), len(torque)) or len(max_trq) != len(speed_rpm):
        raise ConvertError(f"shapes: eff {eta.shape}, speeds {len(speed_rpm)}, torques {len(torque)}")
    if speed_rpm[0] != 0.0 or torque[0] != 0.0 or np.any(np.diff(speed_rpm) <= 0) or np.any(np.diff(torque) <= 0):
        raise ConvertError("the speed and torque axes must start at 0 and increase")
    w = speed_rpm[1:, None] * math.pi / 30.0
    loss = (1.0 / eta[1:, 1:] - 1.0) * torque[None, 1:] * w  # T, omega > 0
    loss = np.hstack([loss[:, :1], loss])  # zero torque: the lowest positive torque's
    loss = np.vstack([loss[:1], loss])  # zero speed: the lowest positive speed's
    lines = ["speed_rpm,torque_nm,vdc_v,loss_w"]
    for i, s in enumerate(speed_rpm):
        for k in range(len(torque) - 1, 0, -1):  # generating: the same loss at -T
            lines.append(f"{s:.10g},{-torque[k]:.10g},{vdc_v:g},{loss[i, k]:.6f}")
        lines += [f"{s:.10g},{torque[k]:.10g},{vdc_v:g},{loss[i, k]:.6f}" for k in range(len(torque))]
    envelope = ["speed_rpm,vdc_v,max_motoring_nm,max_generating_nm"]
    envelope += [f"{s:.10g},{vdc_v:g},{t:.6g},{t:.6g}" for s, t in zip(speed_rpm, max_trq, strict=True)]
    return "\n".join(lines) + "\n", "\n".join(envelope) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="convert_advisor_motor.py", description=__doc__.splitlines()[0])
    parser.add_argument("m_file", type=Path)
    parser.add_argument("--vdc", type=float, required=True, help="the DC voltage the file's notes state")
    parser.add_argument("--out-prefix", type=Path, required=True, help="writes PREFIX_loss.csv, PREFIX_envelope.csv")
    args = parser.parse_args(argv)
    try:
        loss, envelope = convert(args.m_file.read_text(encoding="latin-1"), args.vdc)
    except (OSError, ConvertError) as exc:
        print(f"convert_advisor_motor.py: {args.m_file}: {exc}", file=sys.stderr)
        return 2
    Path(f"{args.out_prefix}_loss.csv").write_text(loss)
    Path(f"{args.out_prefix}_envelope.csv").write_text(envelope)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
