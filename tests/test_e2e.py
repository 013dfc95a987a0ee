"""E2E Profile 1: the firmware's integer CRC and the C agree with autosar-e2e."""

from __future__ import annotations

import e2e as oracle
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_model import e2e
from firmware_model.wire_layout import MESSAGES

frames = st.binary(min_size=2, max_size=8)
data_ids = st.integers(0, 0xFFFF)


def test_crc8_check_value_is_sae_j1850s():
    assert e2e.crc8(b"123456789") == 0x4B == oracle.crc.calculate_crc8(b"123456789")


@settings(max_examples=2000)
@given(data=st.binary(max_size=16), start=st.integers(0, 255), first=st.booleans())
def test_crc8_matches_autosar_e2e_and_the_c(wire_c, data, start, first):
    expected = oracle.crc.calculate_crc8(data, start, first)
    assert e2e.crc8(data, start, first) == expected
    assert wire_c.crc8(data, start, first) == expected


@settings(max_examples=2000)
@given(frame=frames, data_id=data_ids, counter=st.integers(0, 14))
def test_profile1_protect_matches_autosar_e2e_and_the_c(wire_c, frame, data_id, counter):
    ours = bytearray(frame)
    e2e.protect(ours, data_id, counter)
    reference = bytearray(ours)
    oracle.p01.e2e_p01_protect(reference, data_id, increment_counter=False)
    assert ours == reference
    assert oracle.p01.e2e_p01_check(bytearray(ours), data_id)
    layout = next(iter(MESSAGES.values()))._replace(data_id=data_id, dlc=len(frame))
    assert wire_c.protect(layout, frame, counter) == bytes(ours)


def test_counter_wraps_at_15_like_autosar_e2e():
    counter = 13
    frame = bytearray([0, counter, 0, 0])
    for _ in range(5):
        counter = e2e.next_counter(counter)
        oracle.p01.e2e_p01_protect(frame, 0x10A0, increment_counter=True)
        assert frame[1] & 0x0F == counter


@settings(max_examples=500)
@given(frame=frames, data_id=data_ids, bit=st.integers(0, 63))
def test_any_single_bit_flip_is_caught_by_the_crc(frame, data_id, bit):
    good = bytearray(frame)
    e2e.protect(good, data_id, 3)
    bad = bytearray(good)
    bad[(bit // 8) % len(bad)] ^= 1 << (bit % 8)
    assert e2e.Receiver(data_id).check(bytes(bad)) == e2e.Status.WRONG_CRC


def _sequence(counters, data_id=0x1234):
    rx = e2e.Receiver(data_id)
    out = []
    for c in counters:
        frame = bytearray(5)
        e2e.protect(frame, data_id, c)
        out.append(rx.check(bytes(frame)))
    return out


def test_receiver_accepts_steps_of_one_and_two_and_rejects_repeats_and_jumps():
    s = e2e.Status
    assert _sequence([14, 0, 2, 2, 6, 7]) == [s.INITIAL, s.OK, s.OK, s.REPEATED, s.WRONG_SEQUENCE, s.OK]


def test_counter_value_15_is_invalid():
    frame = bytearray(4)
    e2e.protect(frame, 1, 15)
    assert e2e.Receiver(1).check(bytes(frame)) == e2e.Status.WRONG_SEQUENCE


@settings(max_examples=300)
@given(counters=st.lists(st.integers(0, 15), min_size=1, max_size=40), flips=st.lists(st.booleans(), max_size=40))
def test_c_receiver_gives_the_same_verdicts_as_the_python(wire_c, counters, flips):
    layout = MESSAGES[0x120]
    py_rx = e2e.Receiver(layout.data_id)
    c_rx = wire_c.receiver(layout.data_id, e2e.MAX_DELTA_COUNTER)
    for i, c in enumerate(counters):
        frame = bytearray(layout.dlc)
        e2e.protect(frame, layout.data_id, c)
        if i < len(flips) and flips[i]:
            frame[3] ^= 0x10
        assert wire_c.check(c_rx, bytes(frame)) == py_rx.check(bytes(frame))


@pytest.mark.parametrize("layout", MESSAGES.values(), ids=lambda m: m.name)
def test_every_message_has_its_own_data_id(layout):
    assert sum(1 for m in MESSAGES.values() if m.data_id == layout.data_id) == 1
