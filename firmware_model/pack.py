"""Integer pack and unpack of Intel signals, as the generated C does it.

C semantics: a raw value is masked to its length before it is shifted into
the frame (two's complement for signed signals); unpacking shifts and masks
an unsigned value, then sign-extends by subtracting 2^length, never by
shifting a negative number.
"""

from __future__ import annotations

from collections.abc import Sequence

from firmware_model.layout import MessageLayout

_FIELDS: dict[tuple[int, int], tuple[tuple[int, int, int, int], ...]] = {}


def _fields(layout: MessageLayout) -> tuple[tuple[int, int, int, int], ...]:
    """(start bit, mask, sign bit or 0, 2^length or 0) per signal, computed once per message."""
    key = (layout.frame_id, layout.dlc)
    found = _FIELDS.get(key)
    if found is None:
        found = _FIELDS[key] = tuple(
            (s.start_bit, (1 << s.length) - 1, 1 << (s.length - 1) if s.signed else 0, 1 << s.length if s.signed else 0)
            for s in layout.signals
        )
    return found


def pack(layout: MessageLayout, raw: Sequence[int]) -> bytes:
    """Frame bytes for raw signal values in the layout's signal order."""
    word = 0
    for (start, mask, _, _), value in zip(_fields(layout), raw, strict=True):
        word |= (value & mask) << start
    return word.to_bytes(layout.dlc, "little")


def unpack(layout: MessageLayout, data: bytes) -> list[int]:
    """Raw signal values in the layout's signal order (`data` must be `dlc` long)."""
    word = int.from_bytes(data[: layout.dlc], "little")
    out = []
    for start, mask, sign, full in _fields(layout):
        value = (word >> start) & mask
        if sign and value >= sign:
            value -= full
        out.append(value)
    return out
