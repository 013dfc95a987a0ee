"""Receive path of the firmware: frame -> raw signals, or a counted rejection.

Integer only, in the order the C does it: identifier, length, E2E (CRC, then
alive counter), then each payload signal against its DBC range.  It never
raises on a frame's content.
"""

from __future__ import annotations

from enum import IntEnum

from firmware_model import e2e, pack
from firmware_model.layout import MessageLayout
from firmware_model.wire_layout import MESSAGES


class Rejection(IntEnum):
    UNKNOWN_ID = 0
    WRONG_DLC = 1
    BAD_CRC = 2
    COUNTER_REPEAT = 3
    COUNTER_JUMP = 4
    OUT_OF_RANGE = 5


_E2E_REJECTION = {
    e2e.Status.WRONG_CRC: Rejection.BAD_CRC,
    e2e.Status.REPEATED: Rejection.COUNTER_REPEAT,
    e2e.Status.WRONG_SEQUENCE: Rejection.COUNTER_JUMP,
}


class WireReceiver:
    def __init__(self, messages: dict[int, MessageLayout] = MESSAGES, max_delta: int = e2e.MAX_DELTA_COUNTER) -> None:
        self.messages = messages
        self._e2e = {fid: e2e.Receiver(m.data_id, max_delta) for fid, m in messages.items()}
        # the DBC range of each signal; CRC and counter take any value (E2E has judged them)
        self._ranges = {
            fid: tuple((s.raw_min, s.raw_max) if i >= 2 else (0, (1 << s.length) - 1) for i, s in enumerate(m.signals))
            for fid, m in messages.items()
        }
        self.rejected = [0] * len(Rejection)
        self.accepted = 0
        self.last_rejection: Rejection | None = None

    def receive(self, frame_id: int, data: bytes, extended: bool = False) -> tuple[MessageLayout, list[int]] | None:
        layout = None if extended else self.messages.get(frame_id)
        if layout is None:
            return self._reject(Rejection.UNKNOWN_ID)
        if len(data) != layout.dlc:
            return self._reject(Rejection.WRONG_DLC)
        status = self._e2e[frame_id].check(data)
        if status in _E2E_REJECTION:
            return self._reject(_E2E_REJECTION[status])
        raw = pack.unpack(layout, data)
        for (lo, hi), value in zip(self._ranges[frame_id], raw, strict=True):
            if value < lo or value > hi:
                return self._reject(Rejection.OUT_OF_RANGE)
        self.accepted += 1
        self.last_rejection = None
        return layout, raw

    def _reject(self, why: Rejection) -> None:
        self.rejected[why] += 1
        self.last_rejection = why
        return None
