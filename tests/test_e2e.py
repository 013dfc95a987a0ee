"""E2E Profile 1: the firmware's integer CRC and the C agree with autosar-e2e."""

from __future__ import annotations

import ctypes
import shutil
import subprocess
from pathlib import Path

import e2e as oracle
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dbc.codegen import write_c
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


# E2E Profile 1's receiver (AUTOSAR SWS E2E Library, E2E_P01Check), written out by hand: the status of a frame
# with a good CRC whose counter is `step` on from the last one (mod 15); Profile 1's OKSOMELOST (a step within
# MaxDeltaCounter = 2) is accepted as OK here. autosar-e2e has no receiver state machine, so this table is the oracle.
SPEC_STATUS_BY_STEP = {0: "REPEATED", 1: "OK", 2: "OK"} | {step: "WRONG_SEQUENCE" for step in range(3, 15)}


def _protected(counter: int, data_id: int, dlc: int = 5) -> bytes:
    frame = bytearray(dlc)
    frame[1] = counter & 0x0F
    oracle.p01.e2e_p01_protect(frame, data_id, increment_counter=False)  # the CRC by autosar-e2e
    return bytes(frame)


@pytest.mark.parametrize("step", range(16))
@pytest.mark.parametrize("last", range(15))
def test_every_counter_step_gets_the_profile1_status_in_python_and_c(wire_c, last, step):
    data_id = 0x10A0
    received = (last + step) % 15  # a step of 15 comes back to the same counter
    want = SPEC_STATUS_BY_STEP[step % 15]
    py_rx, c_rx = e2e.Receiver(data_id), wire_c.receiver(data_id, e2e.MAX_DELTA_COUNTER)
    for frame, status in ((_protected(last, data_id), "INITIAL"), (_protected(received, data_id), want)):
        assert py_rx.check(frame).name == status
        assert e2e.Status(wire_c.check(c_rx, frame)).name == status


@pytest.mark.parametrize("last", range(15))
def test_counter_15_is_never_a_step_and_a_jump_resynchronises_on_the_jumped_counter(wire_c, last):
    data_id = 0x0123
    py_rx, c_rx = e2e.Receiver(data_id), wire_c.receiver(data_id, e2e.MAX_DELTA_COUNTER)
    jumped = (last + 5) % 15
    sequence = [(last, "INITIAL"), (15, "WRONG_SEQUENCE"), (jumped, "WRONG_SEQUENCE"), ((jumped + 1) % 15, "OK")]
    for counter, status in sequence:
        frame = _protected(counter, data_id)
        assert py_rx.check(frame).name == status
        assert e2e.Status(wire_c.check(c_rx, frame)).name == status


def test_a_frame_of_the_header_alone_is_checked_like_any_other_in_python_and_c(wire_c):
    """Two bytes, CRC and counter, no data (the CRC by autosar-e2e): the receiver's table holds for it too."""
    data_id = 0x10A0
    py_rx, c_rx = e2e.Receiver(data_id), wire_c.receiver(data_id, e2e.MAX_DELTA_COUNTER)
    for counter, status in ((4, "INITIAL"), (5, "OK"), (5, "REPEATED"), (7, "OK"), (11, "WRONG_SEQUENCE")):
        frame = _protected(counter, data_id, dlc=2)
        assert py_rx.check(frame).name == status
        assert e2e.Status(wire_c.check(c_rx, frame)).name == status


@pytest.mark.parametrize("dlc", [0, 1])
def test_a_frame_too_short_for_the_header_is_wrong_crc_and_left_unprotected_in_python(dlc):
    frame = bytearray(b"\x5a"[:dlc])
    e2e.protect(frame, 0x10A0, 3)
    assert frame == bytearray(b"\x5a"[:dlc])
    assert e2e.Receiver(0x10A0).check(bytes(frame)) == e2e.Status.WRONG_CRC


@pytest.mark.parametrize("dlc", [0, 1])
def test_a_frame_too_short_for_the_header_is_wrong_crc_and_left_unprotected_in_c(wire_c, dlc):
    layout = next(iter(MESSAGES.values()))._replace(dlc=dlc)
    frame = b"\x5a"[:dlc]
    assert wire_c.protect(layout, frame, 3) == frame
    assert wire_c.check(wire_c.receiver(layout.data_id, e2e.MAX_DELTA_COUNTER), frame) == e2e.Status.WRONG_CRC


@pytest.mark.parametrize("dlc", [0, 1])
def test_the_crc_of_a_frame_without_data_bytes_covers_the_data_id_alone(wire_c, dlc):
    """Crc_CalculateCRC8 (autosar-e2e) chained over the data ID's low and high byte, then the final XOR."""
    data_id = 0x10A0
    crc = oracle.crc.calculate_crc8(bytes([data_id & 0xFF]), 0xFF, False)
    want = oracle.crc.calculate_crc8(bytes([data_id >> 8]), crc, False) ^ 0xFF
    frame = b"\x5a"[:dlc]
    assert e2e.p01_crc(frame, data_id) == want
    buf = (ctypes.c_uint8 * 1).from_buffer_copy(b"\x5a")
    assert wire_c.lib.e2e_p01_crc(buf, dlc, data_id) == want


def test_the_c_reads_and_writes_nothing_past_a_frame_too_short_for_the_header(tmp_path):
    """Each frame in a heap block of exactly its size under AddressSanitizer (an overread aborts the program)."""
    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.skip("gcc is not installed")
    write_c(tmp_path)
    harness = Path(__file__).parent / "c" / "e2e_short_frames.c"
    exe = tmp_path / "e2e_short_frames"
    subprocess.run(
        [gcc, "-std=c99", "-g", "-fsanitize=address,undefined", "-fno-sanitize-recover=all", f"-I{tmp_path}",
         "-o", str(exe), str(harness), str(tmp_path / "e2e_p01.c")],
        check=True,
    )  # fmt: skip
    run = subprocess.run([str(exe)], capture_output=True, text=True, check=False)
    assert run.returncode == 0, run.stderr[-2000:]
    status = {line.split()[0]: int(line.split()[1]) for line in run.stdout.splitlines()}
    assert status == {"0": e2e.Status.WRONG_CRC, "1": e2e.Status.WRONG_CRC}
