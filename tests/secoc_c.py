"""ctypes binding of the ECU's SecOC room (firmware_model/c/secoc: aes128.c, cmac.c, secoc.c), built alone with
UBSan: the crypto and the SecOC sender/receiver without the rest of the ECU."""

from __future__ import annotations

import ctypes
import shutil
import subprocess
from pathlib import Path

from dbc.cbuild import STRICT_FLAGS
from firmware_model.render import c_secoc_profile

SECOC_DIR = Path(__file__).resolve().parents[1] / "firmware_model" / "c" / "secoc"
SOURCES = ("aes128.c", "cmac.c", "secoc.c")


class AesKey(ctypes.Structure):
    _fields_ = [("round_key", ctypes.c_uint32 * 44)]


class CmacKey(ctypes.Structure):
    _fields_ = [("schedule", AesKey), ("k1", ctypes.c_uint8 * 16), ("k2", ctypes.c_uint8 * 16)]


class Rx(ctypes.Structure):
    _fields_ = [("freshness", ctypes.c_uint32), ("silent_steps", ctypes.c_uint32)]


class Tx(ctypes.Structure):
    _fields_ = [("freshness", ctypes.c_uint32)]


class SecocC:
    def __init__(self, out: Path, extra_flags: tuple[str, ...] = ()) -> None:
        """Built in `out`, with UBSan, or with `extra_flags` last (gcov's) instead."""
        (out / "secoc_profile.h").write_text(c_secoc_profile())
        for path in SECOC_DIR.iterdir():  # beside the build (gcov's counts name their sources there)
            shutil.copyfile(path, out / path.name)
        so = out / "libsecoc.so"
        # UBSan, but in a gcov build: its checks' branches are never taken and would count against the C's
        sanitize = () if extra_flags else ("-fsanitize=undefined", "-fno-sanitize-recover=all")
        cmd = ["gcc", *STRICT_FLAGS, "-O1", "-shared", "-fPIC", *sanitize, *extra_flags, f"-I{out}",
               *(str(out / s) for s in SOURCES), "-o", str(so)]  # fmt: skip
        subprocess.run(cmd, check=True, capture_output=True)
        self.lib = ctypes.CDLL(str(so))
        self.lib.cmac_equal.restype = ctypes.c_bool
        self.lib.secoc_protect.restype = ctypes.c_bool
        self.lib.secoc_verify.restype = ctypes.c_int

    def aes(self, key: bytes, block: bytes) -> bytes:
        schedule, out = AesKey(), ctypes.create_string_buffer(16)
        self.lib.aes128_expand(ctypes.byref(schedule), key)
        self.lib.aes128_encrypt(ctypes.byref(schedule), block, out)
        return out.raw

    def key(self, secret: bytes) -> CmacKey:
        k = CmacKey()
        self.lib.cmac_init(ctypes.byref(k), secret)
        return k

    def cmac(self, key: CmacKey, message: bytes) -> bytes:
        tag = ctypes.create_string_buffer(16)
        self.lib.cmac_tag(ctypes.byref(key), message, ctypes.c_uint32(len(message)), tag)
        return tag.raw

    def equal(self, a: bytes, b: bytes) -> bool:
        return self.lib.cmac_equal(a, b, ctypes.c_uint32(min(len(a), len(b))))

    def protect(self, tx: Tx, key: CmacKey, data_id: int, pdu: bytes) -> bytes | None:
        frame = ctypes.create_string_buffer(pdu.ljust(20, b"\0"), 20)
        ok = self.lib.secoc_protect(ctypes.byref(tx), ctypes.byref(key), ctypes.c_uint16(data_id), frame)
        return frame.raw if ok else None

    def verify(self, rx: Rx, key: CmacKey, data_id: int, frame: bytes) -> int:
        buf = ctypes.create_string_buffer(bytes(frame), max(len(frame), 1))
        return self.lib.secoc_verify(ctypes.byref(rx), ctypes.byref(key), ctypes.c_uint16(data_id), buf,
                                     ctypes.c_uint32(len(frame)))  # fmt: skip

    def step(self, rx: Rx) -> None:
        self.lib.secoc_rx_step(ctypes.byref(rx))
