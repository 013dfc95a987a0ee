"""Frames on the bench: physical values quantised to raw signals, raw payloads to protected frames.

A sender rounds a value to its signal's step and holds it in the signal's DBC
range; `Transmitter` packs the raw payload (the signals after CRC and counter)
with the message's generated packer, which fills the E2E counter and CRC.
"""

from __future__ import annotations

from collections.abc import Callable
from fractions import Fraction

import can
from can.interfaces.virtual import VirtualBus

from dbc.scaling import UNIT, Scales, multiplier
from firmware_model import e2e
from firmware_model.layout import MessageLayout
from firmware_model.wire_codec import CODECS


def quantiser(layout: MessageLayout, signal: str, scales: Scales = UNIT) -> Callable[[float], int]:
    """value -> raw: rounded to the signal's step on the vehicle's wire (`dbc.scaling`), saturated to its range."""
    sig = next(s for s in layout.signals if s.name == signal)
    per_unit = 1.0 / scale(layout, signal, scales)
    lo, hi = sig.raw_min, sig.raw_max

    def raw(value: float) -> int:
        r = round(value * per_unit)
        return lo if r < lo else hi if r > hi else r

    return raw


def scale(layout: MessageLayout, signal: str, scales: Scales = UNIT) -> float:
    """One raw step of a signal on the vehicle's wire, in its unit."""
    step = Fraction(*next(s for s in layout.signals if s.name == signal).scale)
    return float(step * multiplier(scales, signal))


def accept_only(bus: can.BusABC, frame_ids: tuple[int, ...]) -> frozenset[int]:
    """An acceptance filter: the node hears these 11-bit IDs only (a bus that echoes our own frames,
    as UDP multicast does, must not feed them back).

    The node checks the returned set on every frame, which is correct on any
    transport; the bus is given the same filters too, so that socketcan drops
    foreign frames in the kernel, except python-can's virtual bus, whose filter
    would only repeat the set's check, slower, in Python.  What reached the
    socket before its filter is dropped with it: a node sets its filter before
    it talks, and its peer repeats what it must hear first (HIL_TICK(START)).
    """
    if not isinstance(getattr(bus, "inner", bus), VirtualBus):  # a wrapper (hil.faults.inject.FaultyBus): its bus
        bus.set_filters([{"can_id": fid, "can_mask": 0x7FF, "extended": False} for fid in frame_ids])
        while bus.recv(0.0) is not None:
            pass
    return frozenset(frame_ids)


# the ECU's can_frame_t (firmware_model/c/can_frame.h): its flags and room, for the host C and the PIL bridge
FRAME_IDE, FRAME_FDF, FRAME_BRS = 0x01, 0x04, 0x08  # CAN_FRAME_IDE, CAN_FRAME_FDF, CAN_FRAME_BRS
MAX_DLEN = 64  # CANFD_MAX_DLEN


def frame_flags(msg: can.Message) -> int:
    """can_frame_t's flags of a python-can frame."""
    return ((FRAME_IDE if msg.is_extended_id else 0) | (FRAME_FDF if msg.is_fd else 0)
            | (FRAME_BRS if msg.bitrate_switch else 0))  # fmt: skip


class Frame(can.Message):
    """A can.Message whose copy is cheap: python-can's virtual bus deep-copies every frame for every receiver
    through the constructor and its conversions (about a fifth of a lockstep run); this copy sets the same
    fields directly (the payload copied, the rest immutable)."""

    __slots__ = ()

    def __deepcopy__(self, memo: dict | None) -> Frame:
        new = object.__new__(Frame)
        for name in _SCALARS:
            setattr(new, name, getattr(self, name))
        new.data = bytearray(self.data)
        return new


_SCALARS = tuple(s for s in can.Message.__slots__ if s not in ("__weakref__", "data"))


def frame(frame_id: int, data: bytes | bytearray, timestamp: float = 0.0, fd: bool = False, brs: bool = False) -> Frame:
    """An 11-bit data frame: classical, or CAN FD (`fd`) with the bit-rate switch (`brs`)."""
    # positional: timestamp, ID, extended, remote, error frame, channel, DLC, data, FD, rx, BRS
    return Frame(timestamp, frame_id, False, False, False, None, len(data), data, fd, False, brs)


class Transmitter:
    """One message's sender: raw payload -> can.Message with the next alive counter and the CRC."""

    def __init__(self, layout: MessageLayout) -> None:
        self.layout = layout
        self.frame_id = layout.frame_id
        self.dlc = layout.dlc
        self.pack = CODECS[layout.frame_id].pack
        self.counter = 0

    def frame(self, payload: list[int], timestamp: float = 0.0) -> can.Message:
        data = self.pack(self.counter, *payload)
        self.counter = e2e.NEXT_COUNTER[self.counter]
        # positional: timestamp, ID, extended, remote, error frame, channel, DLC, data
        return Frame(timestamp, self.frame_id, False, False, False, None, self.dlc, data)
