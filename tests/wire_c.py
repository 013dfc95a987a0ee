"""ctypes binding of the generated wire C (pack/unpack by frame ID, E2E)."""

from __future__ import annotations

import ctypes
from collections.abc import Sequence
from pathlib import Path

from firmware_model.layout import MessageLayout


class Receiver(ctypes.Structure):
    _fields_ = [
        ("data_id", ctypes.c_uint16),
        ("max_delta", ctypes.c_uint8),
        ("last_counter", ctypes.c_uint8),
        ("has_last", ctypes.c_bool),
    ]


class WireC:
    def __init__(self, path: Path) -> None:
        lib = ctypes.CDLL(str(path))
        u8p, i64p = ctypes.POINTER(ctypes.c_uint8), ctypes.POINTER(ctypes.c_int64)
        lib.wire_pack.argtypes = [ctypes.c_uint32, i64p, u8p, ctypes.c_size_t]
        lib.wire_unpack.argtypes = [ctypes.c_uint32, u8p, ctypes.c_size_t, i64p]
        lib.wire_in_range.argtypes = [ctypes.c_uint32, i64p]
        lib.wire_in_range.restype = ctypes.c_bool
        lib.e2e_crc8.argtypes = [u8p, ctypes.c_size_t, ctypes.c_uint8, ctypes.c_bool]
        lib.e2e_crc8.restype = ctypes.c_uint8
        lib.e2e_p01_crc.argtypes = [u8p, ctypes.c_size_t, ctypes.c_uint16]
        lib.e2e_p01_crc.restype = ctypes.c_uint8
        lib.e2e_p01_protect.argtypes = [u8p, ctypes.c_size_t, ctypes.c_uint16, ctypes.c_uint8]
        lib.e2e_p01_receiver_init.argtypes = [ctypes.POINTER(Receiver), ctypes.c_uint16, ctypes.c_uint8]
        lib.e2e_p01_check.argtypes = [ctypes.POINTER(Receiver), u8p, ctypes.c_size_t]
        lib.e2e_p01_check.restype = ctypes.c_int
        self.lib = lib

    def pack(self, layout: MessageLayout, raw: Sequence[int]) -> bytes:
        values = (ctypes.c_int64 * len(raw))(*raw)
        out = (ctypes.c_uint8 * layout.dlc)()
        n = self.lib.wire_pack(layout.frame_id, values, out, layout.dlc)
        assert n == layout.dlc, f"wire_pack returned {n}"
        return bytes(out)

    def unpack(self, layout: MessageLayout, data: bytes) -> list[int]:
        buf = (ctypes.c_uint8 * len(data)).from_buffer_copy(data)
        values = (ctypes.c_int64 * len(layout.signals))()
        n = self.lib.wire_unpack(layout.frame_id, buf, len(data), values)
        assert n == 0, f"wire_unpack returned {n}"
        return list(values)

    def in_range(self, layout: MessageLayout, raw: Sequence[int]) -> bool:
        return self.lib.wire_in_range(layout.frame_id, (ctypes.c_int64 * len(raw))(*raw))

    def protect(self, layout: MessageLayout, data: bytes, counter: int) -> bytes:
        buf = (ctypes.c_uint8 * len(data)).from_buffer_copy(data)
        self.lib.e2e_p01_protect(buf, len(data), layout.data_id, counter)
        return bytes(buf)

    def crc8(self, data: bytes, start: int, first_call: bool) -> int:
        buf = (ctypes.c_uint8 * max(len(data), 1)).from_buffer_copy(data or b"\0")
        return self.lib.e2e_crc8(buf, len(data), start, first_call)

    def receiver(self, data_id: int, max_delta: int) -> Receiver:
        rx = Receiver()
        self.lib.e2e_p01_receiver_init(ctypes.byref(rx), data_id, max_delta)
        return rx

    def check(self, rx: Receiver, data: bytes) -> int:
        buf = (ctypes.c_uint8 * len(data)).from_buffer_copy(data)
        return self.lib.e2e_p01_check(ctypes.byref(rx), buf, len(data))
