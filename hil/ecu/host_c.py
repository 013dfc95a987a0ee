"""The C VCU (`firmware_model/c/vcu.c` + generated tables) built with gcc and driven through ctypes.

`CVcu` has the interface of `firmware_model.vcu.Vcu`: `step(Inputs) -> Outputs`.
"""

from __future__ import annotations

import ctypes
import shutil
from dataclasses import fields
from importlib import resources
from pathlib import Path

from dbc.cbuild import compile_shared
from firmware_model.calib import Calibration
from firmware_model.calibration import CALIBRATION
from firmware_model.cint import INT32_MAX, INT32_MIN, sat
from firmware_model.io import Inputs, Outputs
from firmware_model.render import c_config, c_tables

HAND_WRITTEN = ("vcu.c", "vcu.h")
VCU_SOURCES = ("vcu.c", "gamma_tables.c")


def write_sources(out_dir: Path, cal: Calibration = CALIBRATION) -> list[Path]:
    """The ECU's controller C into out_dir: vcu.c/.h, gamma_tables.h/.c, vcu_config.h. Returns the .c files."""
    out_dir.mkdir(parents=True, exist_ok=True)
    header, source = c_tables(cal)
    (out_dir / "gamma_tables.h").write_text(header)
    (out_dir / "gamma_tables.c").write_text(source)
    c_dir = resources.files("firmware_model") / "c"
    for name in HAND_WRITTEN:
        with resources.as_file(c_dir / name) as path:
            shutil.copyfile(path, out_dir / name)
    (out_dir / "vcu_config.h").write_text(c_config((out_dir / "vcu.c").read_text()))
    return [out_dir / name for name in VCU_SOURCES]


def build_library(out_dir: Path, cal: Calibration = CALIBRATION, extra_flags: tuple[str, ...] = ()) -> Path:
    return compile_shared(write_sources(out_dir, cal), out_dir / "libvcu.so", extra_flags)


def _struct(name: str, cls: type) -> type[ctypes.Structure]:
    def ctype(f) -> type:
        return ctypes.c_int32 * 4 if f.name.startswith("inv_") or f.name == "setpoint" else ctypes.c_int32

    return type(name, (ctypes.Structure,), {"_fields_": [(f.name, ctype(f)) for f in fields(cls)]})


CInputs = _struct("CInputs", Inputs)
COutputs = _struct("COutputs", Outputs)


STATE_BYTES = 4096  # room for vcu_state_t (a test compiles sizeof against it)


class CVcu:
    """One C VCU instance (its state lives in a ctypes buffer)."""

    def __init__(self, library: Path, strategy: int) -> None:
        self.lib = ctypes.CDLL(str(library))
        self.lib.vcu_step.restype = None
        self.lib.vcu_init.restype = None
        self._state = ctypes.create_string_buffer(STATE_BYTES)
        self.lib.vcu_init(self._state, ctypes.c_int32(strategy))
        self._in = CInputs()
        self._out = COutputs()

    def step(self, inp: Inputs) -> Outputs:
        """One step; an input beyond int32 (the C's type; ctypes would wrap it) is saturated to int32, which is
        out of every signal's range, so the C flags it as the Python model flags the value itself."""
        c_in = self._in
        for f in fields(Inputs):
            value = getattr(inp, f.name)
            if isinstance(value, list):
                getattr(c_in, f.name)[:] = [v if INT32_MIN <= v <= INT32_MAX else sat(v, INT32_MIN, INT32_MAX)
                                            for v in value]  # fmt: skip
            else:
                setattr(c_in, f.name, value if INT32_MIN <= value <= INT32_MAX else sat(value, INT32_MIN, INT32_MAX))
        self.lib.vcu_step(self._state, ctypes.byref(c_in), ctypes.byref(self._out))
        o = self._out
        return Outputs(
            list(o.setpoint), o.enable, o.cmd_mode, o.vcu_mode, o.strategy, o.gamma, o.fault_flags, o.vdc_used
        )
