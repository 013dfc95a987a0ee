"""Receive path of the firmware: frame -> raw signals, or a counted rejection.

Integer only, in the order the C does it: identifier, length, E2E (CRC, then
alive counter), then each payload signal against its DBC range.  On the CAN FD
bus (`fd`, a `firmware_model.secoc_port.SecocPort`) a secured message's frame
is 20 bytes and passes SecOC first; its classical bytes then go the same way.
It never raises on a frame's content.
"""

from __future__ import annotations

from enum import IntEnum

from firmware_model import e2e
from firmware_model.layout import MessageLayout
from firmware_model.secoc import FRAME_BYTES, Verdict
from firmware_model.secoc_port import SecocPort
from firmware_model.wire_codec import CODECS
from firmware_model.wire_layout import MESSAGES


class Rejection(IntEnum):
    UNKNOWN_ID = 0
    WRONG_DLC = 1
    BAD_CRC = 2
    COUNTER_REPEAT = 3
    COUNTER_JUMP = 4
    OUT_OF_RANGE = 5
    AUTHENTICATION = 6  # SecOC refused it (`fd.verdicts` says why)


_REPEATED, _WRONG_SEQUENCE = e2e.Status.REPEATED, e2e.Status.WRONG_SEQUENCE


class WireReceiver:
    def __init__(self, max_delta: int = e2e.MAX_DELTA_COUNTER, fd: SecocPort | None = None) -> None:
        # per frame ID: layout, the generated CRC and unpack (`firmware_model.wire_codec`), the E2E state
        self._by_id = {
            fid: (m, CODECS[fid].crc, CODECS[fid].unpack, e2e.Receiver(m.data_id, max_delta))
            for fid, m in MESSAGES.items()
        }
        self.fd = fd
        self.rejected = [0] * len(Rejection)
        self.accepted = 0
        self.last_rejection: Rejection | None = None

    def receive(
        self, frame_id: int, data: bytes | bytearray, extended: bool = False
    ) -> tuple[MessageLayout, list[int]] | None:
        entry = None if extended else self._by_id.get(frame_id)
        if entry is None:
            return self._reject(Rejection.UNKNOWN_ID)
        layout, crc, unpack, sequence = entry
        if self.fd is not None and layout.secoc_data_id:
            if len(data) != FRAME_BYTES:
                return self._reject(Rejection.WRONG_DLC)
            if self.fd.check(frame_id, data) != Verdict.AUTHENTIC:
                return self._reject(Rejection.AUTHENTICATION)
            data = data[: layout.dlc]
        if len(data) != layout.dlc:
            return self._reject(Rejection.WRONG_DLC)
        if data[0] != crc(data):
            return self._reject(Rejection.BAD_CRC)
        status = sequence.sequence(data[1] & 0x0F)
        if status == _REPEATED:
            return self._reject(Rejection.COUNTER_REPEAT)
        if status == _WRONG_SEQUENCE:
            return self._reject(Rejection.COUNTER_JUMP)
        raw = unpack(data)
        if raw is None:
            return self._reject(Rejection.OUT_OF_RANGE)
        self.accepted += 1
        self.last_rejection = None
        return layout, raw

    def _reject(self, why: Rejection) -> None:
        self.rejected[why] += 1
        self.last_rejection = why
        return None
