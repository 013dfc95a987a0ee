"""Frames on the bench: physical values quantised to raw signals, raw payloads to protected frames.

A sender rounds a value to its signal's step and holds it in the signal's DBC
range; `Transmitter` packs the raw payload (the signals after CRC and counter)
with the firmware's integer packer and adds the E2E counter and CRC.
"""

from __future__ import annotations

from collections.abc import Callable
from fractions import Fraction

import can

from firmware_model import e2e, pack
from firmware_model.layout import MessageLayout


def quantiser(layout: MessageLayout, signal: str) -> Callable[[float], int]:
    """value -> raw: rounded to the signal's step, saturated to its range."""
    sig = next(s for s in layout.signals if s.name == signal)
    per_unit = 1.0 / float(Fraction(*sig.scale))
    lo, hi = sig.raw_min, sig.raw_max

    def raw(value: float) -> int:
        r = round(value * per_unit)
        return lo if r < lo else hi if r > hi else r

    return raw


def scale(layout: MessageLayout, signal: str) -> float:
    """One raw step of a signal, in its unit."""
    return float(Fraction(*next(s for s in layout.signals if s.name == signal).scale))


def accept_only(bus: can.BusABC, frame_ids: tuple[int, ...]) -> None:
    """An acceptance filter: the node hears these 11-bit IDs only (a bus that echoes our own frames,
    as UDP multicast does, must not feed them back)."""
    bus.set_filters([{"can_id": fid, "can_mask": 0x7FF, "extended": False} for fid in frame_ids])


class Transmitter:
    """One message's sender: raw payload -> can.Message with the next alive counter and the CRC."""

    def __init__(self, layout: MessageLayout) -> None:
        self.layout = layout
        self.counter = 0

    def frame(self, payload: list[int], timestamp: float = 0.0) -> can.Message:
        layout = self.layout
        data = bytearray(pack.pack(layout, [0, 0, *payload]))
        e2e.protect(data, layout.data_id, self.counter)
        self.counter = e2e.next_counter(self.counter)
        return can.Message(timestamp=timestamp, arbitration_id=layout.frame_id, is_extended_id=False, data=data)
