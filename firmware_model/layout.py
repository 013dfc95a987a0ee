"""Wire layouts as plain integers: what the generated `wire_layout` module is made of.

Every signal is Intel (little-endian) byte order; raw values are integers, and
`scale` is the exact rational (numerator, denominator) of one raw step in the
signal's unit, so that fixed-point code can state its Q format without floats.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple


class SignalLayout(NamedTuple):
    name: str
    start_bit: int  # Intel start bit (LSB position in the frame)
    length: int
    signed: bool
    raw_min: int
    raw_max: int
    scale: tuple[int, int]  # one raw step = scale[0] / scale[1] units
    unit: str


class MessageLayout(NamedTuple):
    name: str
    frame_id: int
    dlc: int
    cycle_ms: int
    data_id: int  # E2E Profile 1 data ID
    sender: str
    signals: tuple[SignalLayout, ...]
    secoc_data_id: int = 0  # SecOCDataID: 0 when the message is not secured on the CAN FD bus (`dbc.fd`)


class Codec(NamedTuple):
    """A message's generated functions (`firmware_model.wire_codec`)."""

    pack: Callable[..., bytearray]  # (counter, *payload) -> frame with counter and CRC
    crc: Callable[[bytes], int]  # frame -> the CRC byte 0 must hold
    unpack: Callable[[bytes], list[int] | None]  # frame -> raw signals, None if one is out of its DBC range
