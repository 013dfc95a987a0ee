"""The ECU's C (`firmware_model/c`: vcu.c, ecu.c, e2e_p01.c; generated tables and wire code) built with gcc
for this machine and driven through ctypes.

`CVcu` has the interface of `firmware_model.vcu.Vcu`: `step(Inputs) -> Outputs`
(the offline loop files raw values itself); on the bus its `node_logic()` is
`CEcuLogic`, the whole C application (receive path, mailbox, step, transmit)
behind the interface of `hil.bench.vcu_node.VcuLogic`.
"""

from __future__ import annotations

import ctypes
import logging
import shutil
import tempfile
from dataclasses import fields
from importlib import resources
from pathlib import Path

import can

from dbc import transport_ids
from dbc.cbuild import SHARED_FLAGS, STRICT_FLAGS, WIRE_SOURCES, c_compiler, compile_shared, sources_digest
from dbc.codegen import write_c
from firmware_model.calib import Calibration
from firmware_model.cint import INT32_MAX, INT32_MIN, sat
from firmware_model.io import Inputs, Outputs
from firmware_model.render import c_cal_map, c_config, c_secoc_profile, c_tables, xcp_ids
from firmware_model.render_diag import c_diag_tables
from firmware_model.secoc import Verdict
from firmware_model.secoc_port import FdBus
from firmware_model.vcu import unknown_strategy
from firmware_model.wire_layout import SECOC_SENDERS
from hil.bench.frames import FRAME_BRS, FRAME_FDF, MAX_DLEN, frame, frame_flags
from plant import cache

log = logging.getLogger(__name__)

HAND_WRITTEN = ("vcu.c", "vcu.h", "ecu.c", "ecu.h", "ecu_xcp.c", "ecu_uds.c", "can_frame.h", "seed_key.c",
                "seed_key.h", "crc32.c", "crc32.h")  # fmt: skip
SECOC_FILES = ("aes128.c", "aes128.h", "cmac.c", "cmac.h", "secoc.c", "secoc.h")  # firmware_model/c/secoc
XCP_FILES = ("xcp.c", "xcp_cal.c", "xcp_daq.c", "xcp.h")  # firmware_model/c/xcp, the slave
UDS_FILES = ("isotp.c", "isotp.h", "uds.c", "uds_dtc.c", "uds.h", "uds_service.h", "dtc.c", "dtc.h")  # c/uds
VCU_SOURCES = ("vcu.c", "gamma_tables.c")
ECU_SOURCES = (*VCU_SOURCES, "ecu.c", "ecu_xcp.c", "ecu_uds.c", "cal_map.c", "diag_tables.c", "seed_key.c",
               "crc32.c", *(f for f in (*XCP_FILES, *UDS_FILES, *SECOC_FILES) if f.endswith(".c")),
               *WIRE_SOURCES)  # fmt: skip


def write_sources(out_dir: Path, cal: Calibration) -> list[Path]:
    """The controller C into out_dir: vcu.c/.h, gamma_tables.h/.c, vcu_config.h (and ecu.c/.h, ecu_xcp.c, the
    XCP slave, cal_map.h/.c and can_frame.h, which need the wire C of `write_ecu_sources`). Returns the
    controller's .c files."""
    out_dir.mkdir(parents=True, exist_ok=True)
    header, source = c_tables(cal)
    (out_dir / "gamma_tables.h").write_text(header)
    (out_dir / "gamma_tables.c").write_text(source)
    map_header, map_source = c_cal_map(cal)
    (out_dir / "cal_map.h").write_text(map_header)
    (out_dir / "cal_map.c").write_text(map_source)
    diag_header, diag_source = c_diag_tables(cal)
    (out_dir / "diag_tables.h").write_text(diag_header)
    (out_dir / "diag_tables.c").write_text(diag_source)
    c_dir = resources.files("firmware_model") / "c"
    (out_dir / "secoc_profile.h").write_text(c_secoc_profile())
    rooms = (*(f"xcp/{x}" for x in XCP_FILES), *(f"uds/{x}" for x in UDS_FILES), *(f"secoc/{x}" for x in SECOC_FILES))
    for name in (*HAND_WRITTEN, *rooms):
        with resources.as_file(c_dir / name) as path:
            shutil.copyfile(path, out_dir / Path(name).name)
    used = (out_dir / "vcu.c").read_text() + (out_dir / "ecu.c").read_text()
    (out_dir / "vcu_config.h").write_text(c_config(used))
    return [out_dir / name for name in VCU_SOURCES]


def write_ecu_sources(out_dir: Path, cal: Calibration) -> list[Path]:
    """The whole ECU application's C into out_dir (controller, receive/transmit, wire) and its A2L
    (`a2l_path`); returns its .c files."""
    from hil.ecu.a2l import a2l_text

    write_sources(out_dir, cal)
    write_c(out_dir)
    a2l_path(out_dir, cal).write_text(a2l_text(cal), encoding="latin-1")
    return [out_dir / name for name in ECU_SOURCES]


def a2l_path(out_dir: Path, cal: Calibration) -> Path:
    """The A2L beside an ECU's sources: named as the ECU's GET_ID gives it (a tool finds it by that name)."""
    return out_dir / f"{xcp_ids(cal)['a2l_name']}.a2l"


def build_library(out_dir: Path, cal: Calibration, extra_flags: tuple[str, ...] = ()) -> Path:
    """The whole application as a shared library compiled in out_dir."""
    return compile_shared(write_ecu_sources(out_dir, cal), out_dir / "libvcu.so", extra_flags)


def cached_library(cal: Calibration) -> Path:
    """The library for this calibration from the disk cache (`plant.cache`, keyed by the calibration's hash, the
    C sources and the compiler), built there on a miss; the same path for every process that asks."""
    with tempfile.TemporaryDirectory(prefix="shuttle-hil-vcu-") as tmp:
        sources = write_ecu_sources(Path(tmp), cal)
        digest = sources_digest(Path(tmp), c_compiler(), *STRICT_FLAGS, *SHARED_FLAGS)
        return cache.cached(
            "host-c", f"{cal.source_hash}-{digest}.so", lambda: compile_shared(sources, Path(tmp) / "libvcu.so"),
            lambda lib, target: shutil.copyfile(lib, target), lambda path: path, reload=True,
        )  # fmt: skip


def _struct(name: str, cls: type) -> type[ctypes.Structure]:
    def ctype(f) -> type:
        return ctypes.c_int32 * 4 if f.name.startswith("inv_") or f.name == "setpoint" else ctypes.c_int32

    return type(name, (ctypes.Structure,), {"_fields_": [(f.name, ctype(f)) for f in fields(cls)]})


CInputs = _struct("CInputs", Inputs)
COutputs = _struct("COutputs", Outputs)


STATE_BYTES = 4096  # room for vcu_state_t (a test compiles sizeof against it)
ECU_STATE_BYTES = 32768  # room for ecu_t (the same test)
REJECTIONS = 7  # ecu_counts_t.rejected: the reasons of firmware_model.wire_rx.Rejection
TICK_FRAMES = 38  # ECU_TICK_FRAMES


class CFrame(ctypes.Structure):
    """can_frame_t (firmware_model/c/can_frame.h)."""

    _fields_ = [
        ("id", ctypes.c_uint32),
        ("dlc", ctypes.c_uint8),
        ("flags", ctypes.c_uint8),
        ("reserved", ctypes.c_uint8 * 2),
        ("data", ctypes.c_uint8 * MAX_DLEN),
    ]


class CCounts(ctypes.Structure):
    """ecu_counts_t, the first member of ecu_t."""

    _fields_ = [("accepted", ctypes.c_uint32), ("rejected", ctypes.c_uint32 * REJECTIONS), ("steps", ctypes.c_uint32)]


def to_c_frame(msg: can.Message, frame: CFrame) -> None:
    """A python-can frame into can_frame_t: a payload beyond 64 bytes (no CAN frame has one) keeps its length,
    which no message has, and its first 64 bytes."""
    data = msg.data
    n = len(data)
    frame.id, frame.dlc, frame.flags = msg.arbitration_id, min(n, 255), frame_flags(msg)
    ctypes.memmove(frame.data, bytes(data[:MAX_DLEN]), min(n, MAX_DLEN))


def from_c_frame(c: CFrame) -> can.Message:
    return frame(c.id, bytes(c.data[: c.dlc]), fd=bool(c.flags & FRAME_FDF), brs=bool(c.flags & FRAME_BRS))


def set_bus(lib: ctypes.CDLL, state: ctypes.Array, fd: FdBus) -> None:
    """ecu_set_bus: the CAN FD bus, with SecOC and the senders' keys (in `SECOC_SENDERS` order) when `fd` has them."""
    lib.ecu_set_bus.restype = ctypes.c_bool
    keys = fd.key_bytes(SECOC_SENDERS)
    if not lib.ecu_set_bus(state, ctypes.c_uint32(fd.ecu_bus), keys, ctypes.c_uint32(len(keys))):
        raise ValueError("the ECU refused the CAN FD bus's settings")


def _c_state(lib: ctypes.CDLL, strategy: int, buffer: ctypes.Array) -> dict:
    """A C instance as a snapshot keeps it (`hil.bench.snapshot`): its library, strategy and state's bytes (the
    state holds no pointer, so its bytes are all of it)."""
    return {"library": lib._name, "strategy": strategy, "state": buffer.raw}


def _restore(buffer: ctypes.Array, state: dict) -> None:
    ctypes.memmove(buffer, state["state"], len(state["state"]))


class CVcu:
    """One C VCU instance (its state lives in a ctypes buffer)."""

    def __init__(self, library: Path, strategy: int, nv_file: Path | None = None) -> None:
        self.lib = ctypes.CDLL(str(library))
        self.nv_file = nv_file  # the DTC memory's image for the node (`CEcuLogic`)
        self.lib.vcu_step.restype = None
        self.lib.vcu_init.restype = ctypes.c_bool
        self.strategy = strategy
        self._state = ctypes.create_string_buffer(STATE_BYTES)
        if not self.lib.vcu_init(self._state, ctypes.c_int32(strategy)):
            raise ValueError(unknown_strategy(strategy))
        self._in = CInputs()
        self._out = COutputs()

    def __getstate__(self) -> dict:
        return _c_state(self.lib, self.strategy, self._state)

    def __setstate__(self, state: dict) -> None:
        self.__init__(state["library"], state["strategy"])  # a copy: without the NV image's file
        _restore(self._state, state)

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

    def node_logic(self, fd: FdBus | None = None) -> CEcuLogic:
        """The whole C application on the bus (its own state, from the same library)."""
        return CEcuLogic(self.lib, self.strategy, self.nv_file, fd)


class CEcuLogic:
    """ecu.c through ctypes, with the interface of `hil.bench.vcu_node.VcuLogic`."""

    lockstep = True  # unused: the node calls on_tick only in lockstep
    # XCP_CMD (the slave's commands), DIAG_FUNCTIONAL and DIAG_REQUEST (ISO-TP): answered through `replies`
    tool_ids = (*transport_ids("XCP")[:1], *transport_ids("ISOTP")[:2])

    def __init__(self, lib: ctypes.CDLL, strategy: int, nv_file: Path | None = None, fd: FdBus | None = None) -> None:
        """`nv_file`: the DTC memory's non-volatile image, read at start (an image this build refuses leaves the
        memory empty, with a warning) and written whenever it changes (an emulated flash). `fd`: on the CAN FD
        bus (with SecOC when it has keys)."""
        self.lib = lib
        lib.ecu_receive.restype = ctypes.c_bool
        lib.ecu_step.restype = ctypes.c_uint32
        lib.ecu_on_tick.restype = ctypes.c_uint32
        lib.ecu_reply.restype = ctypes.c_bool
        self._state = ctypes.create_string_buffer(ECU_STATE_BYTES)
        lib.ecu_init.restype = ctypes.c_bool
        if not lib.ecu_init(self._state, ctypes.c_int32(strategy)):
            raise ValueError(unknown_strategy(strategy))
        self.strategy = strategy
        self.nv_file = nv_file
        self.fd = fd
        if fd is not None:
            set_bus(lib, self._state, fd)
        lib.ecu_nv_image.restype = ctypes.c_void_p
        lib.ecu_restore_nv.restype = ctypes.c_bool
        if nv_file is not None and nv_file.is_file():
            image = nv_file.read_bytes()
            if not lib.ecu_restore_nv(self._state, image, ctypes.c_uint32(len(image))):
                log.warning("%s: not this build's DTC memory (size, layout or CRC): the memory starts empty", nv_file)
        self._store_nv()
        self.counts = CCounts.from_buffer(self._state)
        self._frame = CFrame()
        self._tick = ctypes.c_uint32()
        self._out = (CFrame * TICK_FRAMES)()

    def __getstate__(self) -> dict:
        return {**_c_state(self.lib, self.strategy, self._state), "fd": self.fd}

    def __setstate__(self, state: dict) -> None:
        self.__init__(ctypes.CDLL(state["library"]), state["strategy"], fd=state["fd"])
        _restore(self._state, state)

    def secoc_verdicts(self) -> list[int]:
        """The secured frames the ECU checked, by `firmware_model.secoc.Verdict`."""
        self.lib.ecu_secoc_verdicts.restype = ctypes.POINTER(ctypes.c_uint32 * len(Verdict))
        return list(self.lib.ecu_secoc_verdicts(self._state).contents)

    @property
    def steps(self) -> int:
        return self.counts.steps

    def receive(self, msg: can.Message) -> int:
        to_c_frame(msg, self._frame)
        if self.lib.ecu_receive(self._state, ctypes.byref(self._frame), ctypes.byref(self._tick)):
            return self._tick.value
        return -1

    def replies(self) -> list[can.Message]:
        """What the ECU sends at once (outside the step) after the tool's frame `receive` took: the XCP answer, or
        the diagnostic port's frames."""
        out = self._replies()
        self._store_nv()
        return out + self._replies()  # a request that waited on the memory's store (ClearDiagnosticInformation)

    def _replies(self) -> list[can.Message]:
        out = []
        while self.lib.ecu_reply(self._state, ctypes.byref(self._frame)):
            out.append(from_c_frame(self._frame))
        return out

    def _store_nv(self) -> None:
        """The DTC memory's image to `nv_file` when it changed (written whole, then renamed over the old one)."""
        size = ctypes.c_uint32()
        address = self.lib.ecu_nv_image(self._state, ctypes.byref(size))
        if address and self.nv_file is not None:
            partial = self.nv_file.with_name(self.nv_file.name + ".partial")
            partial.write_bytes(ctypes.string_at(address, size.value))
            partial.replace(self.nv_file)
        self.lib.ecu_nv_stored(self._state)

    def dtc_image(self) -> bytes:
        """The DTC memory's non-volatile image as it stands (`firmware_model.dtc` reads it)."""
        size = ctypes.c_uint32()
        self.lib.ecu_dtc_image.restype = ctypes.c_void_p
        return ctypes.string_at(self.lib.ecu_dtc_image(self._state, ctypes.byref(size)), size.value)

    def step(self) -> list[can.Message]:
        n = self.lib.ecu_step(self._state, self._out)
        self._store_nv()
        return [from_c_frame(self._out[i]) for i in range(n)]

    def on_tick(self, tick: int) -> list[can.Message]:
        n = self.lib.ecu_on_tick(self._state, ctypes.c_uint32(tick), self._out)
        self._store_nv()
        return [from_c_frame(self._out[i]) for i in range(n)]

    def close(self) -> None:
        """Nothing to release: the state is this object's buffer."""
