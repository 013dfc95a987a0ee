"""Every message and signal over its full range: the cantools codec, the firmware's
generated integer pack/unpack (`firmware_model.wire_codec`) and the compiled C agree byte for byte."""

from __future__ import annotations

from fractions import Fraction

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dbc.codec import Codec
from firmware_model.layout import MessageLayout
from firmware_model.wire_codec import CODECS
from firmware_model.wire_layout import BY_NAME, MESSAGES


def _raw_values(layout: MessageLayout):
    """Counter 0..14 and every payload signal over [raw_min, raw_max] (CRC is computed)."""
    return st.tuples(*(st.integers(s.raw_min, s.raw_max) for s in layout.signals[1:]))


def _physical(layout: MessageLayout, raw) -> dict[str, float]:
    return {s.name: float(Fraction(v) * Fraction(*s.scale)) for s, v in zip(layout.signals[2:], raw[1:], strict=True)}


@pytest.mark.parametrize("name", sorted(BY_NAME), ids=str)
def test_codec_firmware_and_c_agree_byte_for_byte(wire_c, name):
    layout = BY_NAME[name]
    codec = Codec()

    @settings(max_examples=300, deadline=None)
    @given(raw=_raw_values(layout))
    def check(raw):
        counter = raw[0]
        python_side = codec.encode_data(name, _physical(layout, raw), counter=counter)
        firmware = CODECS[layout.frame_id].pack(*raw)
        c_side = wire_c.protect(layout, wire_c.pack(layout, (0, *raw)), counter)
        assert python_side == bytes(firmware) == c_side
        expected = [python_side[0], *raw]
        assert CODECS[layout.frame_id].unpack(python_side) == expected
        assert CODECS[layout.frame_id].crc(python_side) == python_side[0]
        assert wire_c.unpack(layout, python_side) == expected
        decoded = codec.db.get_message_by_name(name).decode(python_side, scaling=False, decode_choices=False)
        assert [decoded[s.name] for s in layout.signals] == expected

    check()


@pytest.mark.parametrize("layout", MESSAGES.values(), ids=lambda m: m.name)
def test_signed_extremes_survive_the_round_trip(wire_c, layout):
    for pick in (lambda s: s.raw_min, lambda s: s.raw_max):
        payload = [pick(s) for s in layout.signals[2:]]
        data = bytes(CODECS[layout.frame_id].pack(0, *payload))
        raw = [data[0], 0, *payload]
        assert CODECS[layout.frame_id].unpack(data) == raw == wire_c.unpack(layout, data)
        assert wire_c.pack(layout, raw) == data


@pytest.mark.parametrize("layout", MESSAGES.values(), ids=lambda m: m.name)
def test_generated_unpack_refuses_exactly_the_frames_with_a_signal_outside_its_dbc_range(layout):
    db_message = Codec().db.get_message_by_frame_id(layout.frame_id)

    @settings(max_examples=300, deadline=None)
    @given(data=st.binary(min_size=layout.dlc, max_size=layout.dlc))
    def check(data):
        decoded = db_message.decode(data, scaling=False, decode_choices=False)
        inside = all(s.raw_min <= decoded[s.name] <= s.raw_max for s in layout.signals[2:])
        got = CODECS[layout.frame_id].unpack(data)
        assert (got is not None) == inside
        if inside:
            assert got == [decoded[s.name] for s in layout.signals]

    check()


def _bit_range(signal) -> tuple[int, int]:
    """The raw values a signal's bits can hold."""
    half = 1 << (signal.length - 1)
    return (-half, half - 1) if signal.is_signed else (0, 2 * half - 1)


def _dbc_raw_bounds(signal) -> tuple[int, int]:
    """A signal's range in raw counts from cantools' physical minimum and maximum (raw = (phys - offset) / scale),
    or its bit width's when the DBC gives none."""
    width = _bit_range(signal)
    lo = width[0] if signal.minimum is None else round((signal.minimum - signal.offset) / signal.scale)
    hi = width[1] if signal.maximum is None else round((signal.maximum - signal.offset) / signal.scale)
    return lo, hi


@pytest.mark.parametrize("layout", MESSAGES.values(), ids=lambda m: m.name)
def test_c_and_python_accept_each_signal_exactly_within_the_dbcs_minimum_and_maximum(wire_c, layout):
    """Each payload signal at its DBC bounds and one count past them (where its bits can hold it), the others
    inside: the C range check and the Python receive path accept exactly the values cantools' range allows."""
    signals = Codec().db.get_message_by_frame_id(layout.frame_id).signals
    bounds = [_dbc_raw_bounds(s) for s in signals]
    inside = [0, 0, *(lo for lo, _ in bounds[2:])]
    for i in range(2, len(signals)):
        lo, hi = bounds[i]
        wire_lo, wire_hi = _bit_range(signals[i])
        for value in sorted(v for v in {lo - 1, lo, hi, hi + 1} if wire_lo <= v <= wire_hi):
            raw = inside.copy()
            raw[i] = value
            expected = lo <= value <= hi
            assert wire_c.in_range(layout, raw) == expected, (signals[i].name, value)
            received = CODECS[layout.frame_id].unpack(wire_c.pack(layout, raw))
            assert (received is not None) == expected, (signals[i].name, value)
