"""AUTOSAR E2E Profile 1 style protection, integer code that mirrors `c/e2e_p01.c`.

Frame layout (checked against the DBC by the code generator): byte 0 is the
CRC, the low nibble of byte 1 the alive counter 0..14.  The CRC is CRC-8 SAE
J1850 (polynomial 0x1D) in AUTOSAR's Crc_CalculateCRC8 form, over the data
ID's low byte, its high byte, then bytes 1..DLC-1 (data ID mode "both").
"""

from __future__ import annotations

import functools
from enum import IntEnum

CRC8_POLY = 0x1D
CRC8_INIT = 0xFF
CRC8_XOR = 0xFF
COUNTER_MODULO = 15  # Profile 1 counters run 0..14
MAX_DELTA_COUNTER = 2  # one lost frame is tolerated, two are not
HEADER_BYTES = 2  # CRC, counter: a shorter frame cannot be verified (WRONG_CRC) nor protected (left as it is)


def _crc8_table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = ((crc << 1) ^ CRC8_POLY) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table.append(crc)
    return tuple(table)


CRC8_TABLE = _crc8_table()


def crc8(data: bytes, start: int = CRC8_INIT, first_call: bool = True) -> int:
    """Crc_CalculateCRC8: SAE J1850, init 0xFF, final XOR 0xFF, chainable."""
    crc = CRC8_INIT if first_call else start ^ CRC8_XOR
    for byte in data:
        crc = CRC8_TABLE[crc ^ byte]
    return crc ^ CRC8_XOR


@functools.lru_cache(maxsize=256)
def after_data_id(data_id: int) -> int:
    """The CRC register after the data ID's two bytes: a constant per message (C would precompute it).

    Profile 1 chains Crc_CalculateCRC8 with start value 0xFF and "not first call",
    so the register starts at 0xFF ^ 0xFF = 0 and each call's final XOR is undone
    by the next call's: the result is the bare register after the last byte.
    """
    crc = CRC8_TABLE[(CRC8_INIT ^ CRC8_XOR) ^ (data_id & 0xFF)]
    return CRC8_TABLE[crc ^ (data_id >> 8)]


def p01_crc(frame: bytes, data_id: int) -> int:
    """Crc_CalculateCRC8 chained over data ID low, data ID high, then bytes 1..n-1."""
    crc = after_data_id(data_id)
    table = CRC8_TABLE
    for i in range(1, len(frame)):
        crc = table[crc ^ frame[i]]
    return crc


def protect(frame: bytearray, data_id: int, counter: int) -> None:
    """Write the counter into byte 1's low nibble and the CRC into byte 0 (a frame without room for them is left
    as it is)."""
    if len(frame) < HEADER_BYTES:
        return
    frame[1] = (frame[1] & 0xF0) | (counter & 0x0F)
    frame[0] = p01_crc(frame, data_id)


class Status(IntEnum):
    OK = 0
    INITIAL = 1  # first frame seen: accepted, starts the sequence
    REPEATED = 2
    WRONG_SEQUENCE = 3
    WRONG_CRC = 4


class Receiver:
    """Per-message check of CRC and alive counter."""

    def __init__(self, data_id: int, max_delta: int = MAX_DELTA_COUNTER) -> None:
        self.data_id = data_id
        self.max_delta = max_delta
        self.last_counter = -1  # none yet

    def check(self, frame: bytes) -> Status:
        if len(frame) < HEADER_BYTES or frame[0] != p01_crc(frame, self.data_id):
            return Status.WRONG_CRC
        return self.sequence(frame[1] & 0x0F)

    def sequence(self, counter: int) -> Status:
        """The alive counter of a frame whose CRC is good."""
        if counter >= COUNTER_MODULO:
            return Status.WRONG_SEQUENCE
        if self.last_counter < 0:
            self.last_counter = counter
            return Status.INITIAL
        delta = (counter - self.last_counter) % COUNTER_MODULO
        if delta == 0:
            return Status.REPEATED
        self.last_counter = counter  # resynchronise on a jump; the jumped frame is still rejected
        return Status.OK if delta <= self.max_delta else Status.WRONG_SEQUENCE


def next_counter(counter: int) -> int:
    return (counter + 1) % COUNTER_MODULO


NEXT_COUNTER = tuple(next_counter(c) for c in range(COUNTER_MODULO))  # the same as a table
