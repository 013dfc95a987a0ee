"""The frame records of the ecu harness's input
(tests/fuzz/fuzz_ecu.c reads them; so do the plant-side harness tests/fuzz/fuzz_plant_rx.py and the corpus's
tests): one configuration byte, then [id low, id high (11 bits), length | 0x80 for a CAN FD frame, payload] per
frame. Light (python-can only), so that a harness can import it
without the bench."""

from __future__ import annotations

import struct

import can


def ecu_record(msg: can.Message) -> bytes:
    length = len(msg.data) | (0x80 if msg.is_fd else 0)
    return struct.pack("<HB", msg.arbitration_id, length) + bytes(msg.data)


def ecu_input(data: bytes) -> tuple[int, list[can.Message]]:
    """An ecu harness input read as fuzz_ecu.c reads it: its configuration byte and its frames."""
    frames, at = [], 1
    while at + 3 <= len(data):
        frame_id = (data[at] | data[at + 1] << 8) & 0x7FF
        fd = bool(data[at + 2] & 0x80)
        length = min(data[at + 2] & 0x7F, 64)
        at += 3
        payload = data[at : at + length]
        at += len(payload)
        frames.append(can.Message(arbitration_id=frame_id, data=payload, is_fd=fd, bitrate_switch=fd,
                                  is_extended_id=False, check=False))  # fmt: skip
    return data[0] if data else 0, frames
