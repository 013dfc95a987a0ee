"""SecOC (AUTOSAR Secure Onboard Communication) on the CAN FD bus's secured messages: the profile, one message's
sender and receiver; the Python twin of `c/secoc/secoc.c` (the CMAC is `cryptography`'s, NIST SP 800-38B).

A secured frame is 20 bytes (CAN FD, DLC 11):

    bytes 0..7    the authentic PDU: the classical message's bytes (E2E CRC and counter included), zero padded
    bytes 8..9    the freshness value's low 16 bits, little-endian (the DBC's Intel signal)
    bytes 10..17  the authenticator: the first 8 bytes (64 bits) of AES-128-CMAC over
                  data ID (2 bytes, big-endian) | bytes 0..7 | full freshness value (4 bytes, big-endian)
    bytes 18..19  zero

The authenticator's input follows AUTOSAR SecOC's DataToAuthenticator (data ID, the secured part of the PDU, the
complete freshness value): 14 bytes, one AES block. Each message has its own freshness value, a 32-bit counter of
its sender, one up per frame from 1; the receiver keeps the last value it accepted and rebuilds the full value
from the 16 bits carried.
"""

from __future__ import annotations

import hmac
from enum import IntEnum

from cryptography.hazmat.primitives import cmac
from cryptography.hazmat.primitives.ciphers import algorithms

KEY_BYTES = 16  # AES-128
PDU_BYTES = 8
FRESHNESS_OFFSET, FRESHNESS_BYTES = 8, 2
MAC_OFFSET, MAC_BYTES = 10, 8
FRAME_BYTES = 20  # a valid CAN FD length (DLC 11)
FRESHNESS_MAX = 0xFFFFFFFF  # the full value's last: a sender there sends no more (its key must be renewed)
CARRIED = 1 << (8 * FRESHNESS_BYTES)
AHEAD_MAX = CARRIED // 2 - 1  # a carried value more than this ahead is taken as behind: a replay
# A frame may be WINDOW values ahead of the last accepted, plus one per receiver step since: a sender's value
# cannot move faster than one per frame, and it sends at most one frame of a message per 10 ms step.
WINDOW = 16
FD_LENGTHS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64)  # a CAN FD frame's payloads, by DLC code


class Verdict(IntEnum):
    """A receiver's answer to a secured frame, in the order `secoc.c` checks (`secoc_verdict_t`)."""

    AUTHENTIC = 0
    MAC_FAILED = 1
    REPLAYED = 2  # a freshness value not after the last accepted one
    OUT_OF_WINDOW = 3  # ahead by more than the window allows
    MALFORMED = 4  # not 20 bytes, or padding not zero


def authenticator_input(data_id: int, pdu: bytes, freshness: int) -> bytes:
    """DataToAuthenticator: data ID, the PDU's 8 bytes, the complete freshness value."""
    return data_id.to_bytes(2, "big") + bytes(pdu) + freshness.to_bytes(4, "big")


class _Keyed:
    """One message's key and data ID, the CMAC keyed once."""

    def __init__(self, key: bytes, data_id: int) -> None:
        if len(key) != KEY_BYTES:
            raise ValueError(f"a SecOC key is {KEY_BYTES} bytes, got {len(key)}")
        self._key = bytes(key)
        self._cmac = cmac.CMAC(algorithms.AES(self._key))
        self.data_id = data_id
        self.freshness = 0  # the last value sent or accepted

    def __getstate__(self) -> dict:
        """Picklable (a snapshot, a process pool's task): the CMAC is keyed again from the key."""
        return {k: v for k, v in self.__dict__.items() if k != "_cmac"}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._cmac = cmac.CMAC(algorithms.AES(self._key))

    def _mac(self, pdu: bytes, freshness: int) -> bytes:
        c = self._cmac.copy()
        c.update(authenticator_input(self.data_id, pdu, freshness))
        return c.finalize()[:MAC_BYTES]


class Sender(_Keyed):
    """One secured message's sender: its freshness value and authenticator."""

    def protect(self, pdu: bytes) -> bytes | None:
        """The secured frame of an authentic PDU (up to 8 bytes, zero padded), with the next freshness value; None
        once the value is exhausted (`FRESHNESS_MAX`): nothing is sent."""
        if len(pdu) > PDU_BYTES:
            raise ValueError(f"an authentic PDU is at most {PDU_BYTES} bytes, got {len(pdu)}")
        if self.freshness == FRESHNESS_MAX:
            return None
        self.freshness += 1
        return self.frame_at(pdu, self.freshness)

    def frame_at(self, pdu: bytes, freshness: int) -> bytes:
        """The secured frame of a PDU at a given freshness value (the sender's state unchanged)."""
        body = bytes(pdu).ljust(PDU_BYTES, b"\0")
        carried = (freshness % CARRIED).to_bytes(FRESHNESS_BYTES, "little")
        return body + carried + self._mac(body, freshness) + bytes(FRAME_BYTES - MAC_OFFSET - MAC_BYTES)


def unauthenticated(pdu: bytes) -> bytes:
    """A secured frame of a PDU with its freshness and authenticator zero (no key, or the value exhausted):
    receivers with SecOC refuse it, those without take it."""
    return bytes(pdu).ljust(FRAME_BYTES, b"\0")


def carried(frame: bytes) -> int:
    """The freshness value's low bits a secured frame carries."""
    return int.from_bytes(frame[FRESHNESS_OFFSET : FRESHNESS_OFFSET + FRESHNESS_BYTES], "little")


class Receiver(_Keyed):
    """One secured message's receiver: the last freshness value accepted, the steps since."""

    def __init__(self, key: bytes, data_id: int) -> None:
        super().__init__(key, data_id)
        self.silent_steps = 0

    def step(self) -> None:
        """One receiver step has passed: the window grows by one (up to `AHEAD_MAX`)."""
        self.silent_steps = min(self.silent_steps + 1, AHEAD_MAX)

    def verify(self, frame: bytes) -> Verdict:
        """The frame's verdict; an AUTHENTIC frame's value becomes the last accepted (its PDU is `frame[:8]`)."""
        if len(frame) != FRAME_BYTES or any(frame[MAC_OFFSET + MAC_BYTES :]):
            return Verdict.MALFORMED
        ahead = (carried(frame) - self.freshness) % CARRIED
        if ahead == 0 or ahead > AHEAD_MAX:
            return Verdict.REPLAYED
        if ahead > min(WINDOW + self.silent_steps, AHEAD_MAX) or self.freshness + ahead > FRESHNESS_MAX:
            return Verdict.OUT_OF_WINDOW
        freshness = self.freshness + ahead
        tag = frame[MAC_OFFSET : MAC_OFFSET + MAC_BYTES]
        if not hmac.compare_digest(self._mac(frame[:PDU_BYTES], freshness), tag):
            return Verdict.MAC_FAILED
        self.freshness = freshness
        self.silent_steps = 0
        return Verdict.AUTHENTIC
