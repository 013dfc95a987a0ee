"""Integer pack and unpack of Intel signals, as the generated C does it.

C semantics: a raw value is masked to its length before it is shifted into
the frame (two's complement for signed signals); unpacking shifts and masks
an unsigned value, then sign-extends by subtracting 2^length, never by
shifting a negative number.
"""

from __future__ import annotations

from collections.abc import Sequence

from firmware_model.layout import MessageLayout


def pack(layout: MessageLayout, raw: Sequence[int]) -> bytes:
    """Frame bytes for raw signal values in the layout's signal order."""
    word = 0
    for sig, value in zip(layout.signals, raw, strict=True):
        word |= (value & ((1 << sig.length) - 1)) << sig.start_bit
    return word.to_bytes(layout.dlc, "little")


def unpack(layout: MessageLayout, data: bytes) -> list[int]:
    """Raw signal values in the layout's signal order (`data` must be `dlc` long)."""
    word = int.from_bytes(data[: layout.dlc], "little")
    out = []
    for sig in layout.signals:
        value = (word >> sig.start_bit) & ((1 << sig.length) - 1)
        if sig.signed and value >= 1 << (sig.length - 1):
            value -= 1 << sig.length
        out.append(value)
    return out
