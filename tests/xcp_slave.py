"""The XCP slave of the ECU's C (firmware_model/c/xcp/) in a test application (tests/c/xcp_test_app.c: a
measurement area, a calibration segment of parameters with limits, identification strings), as a node on
python-can's virtual bus that pyxcp, a real master, talks to; and the seed-and-key function as documented."""

from __future__ import annotations

import ctypes
import subprocess
import threading
from collections.abc import Iterator
from pathlib import Path

import can
import pytest

ROOT = Path(__file__).resolve().parents[1]
CMD_ID, RES_ID = 0x6E0, 0x6E1
MEAS, CAL, IDS = 0x00010000, 0x00020000, 0x00030000
SECRETS = (0x5EC0CA1B, 0x0DA0F00D)


class Frame(ctypes.Structure):
    _fields_ = [("id", ctypes.c_uint32), ("dlc", ctypes.c_uint8), ("flags", ctypes.c_uint8),
                ("reserved", ctypes.c_uint8 * 2), ("data", ctypes.c_uint8 * 64)]  # fmt: skip


def build(out: Path) -> ctypes.CDLL:
    c = ROOT / "firmware_model" / "c"
    subprocess.run(
        ["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O1", "-shared", "-fPIC",
         "-fsanitize=undefined", "-fno-sanitize-recover=undefined", f"-I{c}", f"-I{c / 'xcp'}",
         str(ROOT / "tests" / "c" / "xcp_test_app.c"),
         *(str(c / "xcp" / name) for name in ("xcp.c", "xcp_cal.c", "xcp_daq.c")),
         str(c / "seed_key.c"), str(c / "crc32.c"),
         "-o", str(out)],
        check=True,
    )  # fmt: skip
    so = ctypes.CDLL(str(out))
    so.t_command.restype = ctypes.c_bool
    so.t_event.restype = ctypes.c_uint32
    so.t_ecu_page.restype = ctypes.c_uint8
    for name in ("t_meas", "t_working", "t_reference"):
        getattr(so, name).restype = ctypes.POINTER(ctypes.c_uint8 * 64)
    return so


def key_of(seed: int, secret: int) -> int:
    """The documented key function (xcp.c, xcp_key), written here from its description."""
    m = 0xFFFFFFFF
    k = seed ^ secret
    k = ((k ^ (k >> 16)) * 0x045D9F3B) & m
    k = ((k ^ (k >> 16)) * 0x045D9F3B) & m
    return k ^ (k >> 16)


def seed_n_key(resource: int, seed: bytes) -> bytes:
    secret = SECRETS[0] if resource == 1 else SECRETS[1]
    return key_of(int.from_bytes(seed, "little"), secret).to_bytes(4, "little")


class Slave:
    """The C slave freshly initialised: `command()` called directly, and on a bus channel if one is given, a node
    (command frames in from the bus, answers out; DAQ on `event()`)."""

    def __init__(self, lib, channel: str | None = None, seed: int = 1234) -> None:
        self.lib = lib
        self.lock = threading.Lock()
        lib.t_init(seed, *SECRETS)
        self.channel = channel
        self.bus = None if channel is None else can.Bus(interface="virtual", channel=channel)
        self.running = True
        self.thread = threading.Thread(target=self._serve, daemon=True)
        if self.bus is not None:
            self.thread.start()

    def command(self, data: bytes) -> bytes | None:
        cmd, res = Frame(CMD_ID, len(data)), Frame()
        cmd.data[: len(data)] = list(data)
        with self.lock:
            answered = self.lib.t_command(ctypes.byref(cmd), ctypes.byref(res))
        return bytes(res.data[: res.dlc]) if answered else None

    def event(self) -> None:
        out = (Frame * 24)()
        with self.lock:
            n = self.lib.t_event(out)
        for f in out[:n]:
            self.bus.send(can.Message(arbitration_id=RES_ID, data=bytes(f.data[: f.dlc]), is_extended_id=False))

    def _serve(self) -> None:
        while self.running:
            msg = self.bus.recv(0.02)
            if msg is not None and msg.arbitration_id == CMD_ID:
                answer = self.command(bytes(msg.data))
                if answer is not None:
                    self.bus.send(can.Message(arbitration_id=RES_ID, data=answer, is_extended_id=False))

    def close(self) -> None:
        self.running = False
        if self.bus is not None:
            self.thread.join()
            self.bus.shutdown()


def config():  # -> pyxcp.config.PyXCP
    """pyxcp's configuration for the test slave: the ECU's (`hil.ecu.xcp_master`), with the test's secrets."""
    from hil.ecu.xcp_master import pyxcp_config

    return pyxcp_config(timeout_s=0.5, key_function=seed_n_key)


def error_code(excinfo) -> int:
    """The XCP error code of a pytest.raises(XcpResponseError) context."""
    return int(excinfo.value.get_error_code())


@pytest.fixture(scope="session")
def xcp_lib(tmp_path_factory) -> ctypes.CDLL:
    """The test application with the slave, built once (tests/conftest.py makes it a fixture of every test)."""
    return build(tmp_path_factory.mktemp("xcp") / "libxcp_test.so")


@pytest.fixture
def xcp_slave(xcp_lib, request) -> Iterator[Slave]:
    """The slave freshly initialised, on a virtual bus channel of the test's own."""
    node = Slave(xcp_lib, f"xcp-{request.node.name}")
    yield node
    node.close()

