"""Firmware benchmarks (run on demand, not in CI): `python bench/bench_firmware.py`.

Prints, side by side from this one run:
- the VCU step per call: the Python model, the C through ctypes, and the C natively
  (gcc -O2, a timing loop over the recorded Manhattan inputs);
- the full Manhattan closed loop (108,900 steps, vdclink) with the float, the
  fixed (Python firmware) and the c (compiled, ctypes) controller.
"""

from __future__ import annotations

import argparse
import struct
import subprocess
import tempfile
from dataclasses import fields
from pathlib import Path

from timing import best_of

from dbc.cbuild import STRICT_FLAGS
from dbc.scaling import UNIT
from firmware_model.calibration import CALIBRATION
from firmware_model.config import VDCLINK
from firmware_model.io import Inputs
from firmware_model.vcu import Vcu
from hil.ecu.fixed_controller import FixedController
from hil.ecu.host_c import CVcu, build_library, write_sources
from plant.cycle import load_shipped
from plant.maps import default_map
from plant.params import DEFAULT
from plant.simulate import simulate

BENCH_C = Path(__file__).with_name("c") / "vcu_bench.c"


class Recorder:
    def __init__(self, vcu) -> None:
        self.vcu, self.inputs = vcu, []

    def step(self, inp: Inputs):
        self.inputs.append(Inputs(**{f.name: list(v) if isinstance(v := getattr(inp, f.name), list) else v
                                     for f in fields(Inputs)}))  # fmt: skip
        return self.vcu.step(inp)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    lm = default_map(DEFAULT)
    cycle = load_shipped("manhattan")
    with tempfile.TemporaryDirectory() as tmp:
        lib = build_library(Path(tmp) / "lib", CALIBRATION)
        rec = Recorder(Vcu(CALIBRATION, VDCLINK))
        simulate(cycle, "vdclink", loss_map=lm, controller=FixedController(rec, DEFAULT, UNIT))
        trace = rec.inputs
        n = len(trace)

        def python_steps() -> None:
            vcu = Vcu(CALIBRATION, VDCLINK)
            for inp in trace:
                vcu.step(inp)

        def ctypes_steps() -> None:
            vcu = CVcu(lib, VDCLINK)
            for inp in trace:
                vcu.step(inp)

        py_s = best_of(python_steps, args.repeat)
        ct_s = best_of(ctypes_steps, args.repeat)
        src = write_sources(Path(tmp) / "native", CALIBRATION)
        exe = Path(tmp) / "vcu_bench"
        cmd = ["gcc", *STRICT_FLAGS, "-O2", f"-I{src[0].parent}", "-o", str(exe), str(BENCH_C), *map(str, src)]
        subprocess.run(cmd, check=True)
        blob = b"".join(struct.pack(f"<{len(i.flat())}i", *i.flat()) for i in trace)
        native = subprocess.run([str(exe), "20", str(VDCLINK)], input=blob, capture_output=True, check=True)
        native_ns = float(native.stdout.split()[1])
        print(f"VCU step over the recorded Manhattan inputs ({n} steps):")
        print(f"  {'':<22}{'us/step':>10}{'x native':>10}")
        per_step = (
            ("Python model", py_s / n * 1e6),
            ("C via ctypes", ct_s / n * 1e6),
            ("C native -O2", native_ns / 1e3),
        )
        for name, us in per_step:
            print(f"  {name:<22}{us:>10.2f}{us * 1e3 / native_ns:>10.0f}")

        print("full Manhattan closed loop, vdclink:")
        print(f"  {'controller':<22}{'best s':>10}{'x float':>10}")
        controllers = {
            "float": lambda: None,
            "fixed": lambda: FixedController(Vcu(CALIBRATION, VDCLINK), DEFAULT, UNIT),
            "c": lambda: FixedController(CVcu(lib, VDCLINK), DEFAULT, UNIT, "c"),
        }
        times = {
            name: best_of(lambda make=make: simulate(cycle, "vdclink", loss_map=lm, controller=make()), args.repeat)
            for name, make in controllers.items()
        }
        for name, s in times.items():
            print(f"  {name:<22}{s:>10.2f}{s / times['float']:>10.2f}")


if __name__ == "__main__":
    main()
