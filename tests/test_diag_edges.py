"""The diagnostic port's remaining rules, straight into the host C ECU's logic (no bus): conditions a moving
vehicle refuses, an answer too long, the records one by one, DTC setting back on, the frames ISO-TP ignores, and
the guards of the ISO-TP and UDS entry points. Expected bytes are ISO 14229-1's and ISO 15765-2's."""

from __future__ import annotations

import ctypes

import can
import pytest

from firmware_model.config import VDCLINK
from hil.ecu.host_c import CEcuLogic
from tests.uds_tester import REQUEST, key_of
from tests.vcu_inputs import HEALTHY, PlantFrames

U0111 = b"\xc1\x11\x00"


def _frame(data: bytes) -> can.Message:
    return can.Message(arbitration_id=REQUEST, data=data, is_extended_id=False)


def _send(logic: CEcuLogic, data: bytes) -> list[bytes]:
    logic.receive(_frame(data))
    return [bytes(f.data) for f in logic.replies()]


def _ask(logic: CEcuLogic, request: bytes) -> bytes:
    """A request (segmented if it must be), its answer reassembled (flow control CTS, BS 0, STmin 0)."""
    if len(request) <= 7:
        frames = _send(logic, bytes([len(request), *request]))
    else:
        _send(logic, bytes([0x10 | len(request) >> 8, len(request) & 0xFF, *request[:6]]))
        frames = []
        for sn, at in enumerate(range(6, len(request), 7), start=1):
            frames = _send(logic, bytes([0x20 | sn & 0xF, *request[at : at + 7]]))
    if frames[0][0] >> 4 == 0:
        return frames[0][1 : 1 + frames[0][0]]
    n = (frames[0][0] & 0xF) << 8 | frames[0][1]
    body = frames[0][2:]
    while len(body) < n:
        body += b"".join(f[1:] for f in _send(logic, b"\x30\x00\x00"))
    return body[:n]


@pytest.fixture
def logic(vcu_c):
    return CEcuLogic(ctypes.CDLL(str(vcu_c)), VDCLINK)


def _unlocked(logic: CEcuLogic) -> None:
    assert _ask(logic, b"\x10\x03")[:2] == b"\x50\x03"
    seed = int.from_bytes(_ask(logic, b"\x27\x01")[2:], "big")
    assert _ask(logic, b"\x27\x02" + key_of(seed).to_bytes(4, "big")) == b"\x67\x02"


def test_a_moving_vehicle_refuses_a_reset_and_a_strategy_write(logic):
    moving = HEALTHY.__class__(**{**HEALTHY.__dict__, "inv_speed": [2000] * 4})  # 500 rpm
    for msg in PlantFrames().step(0, moving)[:-1]:  # the inverters' frames into the mailbox: moving
        logic.receive(msg)
    _unlocked(logic)
    assert _ask(logic, b"\x11\x01") == b"\x7f\x11\x22"  # conditionsNotCorrect
    assert _ask(logic, b"\x2e\x01\x06\x01") == b"\x7f\x2e\x22"
    assert _ask(logic, b"\x11\x01\x00") == b"\x7f\x11\x13"


def test_an_answer_longer_than_the_buffer_is_refused_and_unknown_dids_are_left_out(logic):
    assert _ask(logic, b"\x22" + b"\xf1\x89" * 8) == b"\x7f\x22\x14"  # 8 x 34 bytes > 256: responseTooLong
    assert _ask(logic, b"\x22\x12\x34\x01\x06") == b"\x62\x01\x06\x02"  # 0x1234 left out
    assert _ask(logic, b"\x22\xf1\x89\x00") == b"\x7f\x22\x13"  # an odd DID byte


def test_the_records_one_by_one_and_dtc_setting_back_on(logic):
    for k in range(5):
        logic.on_tick(k)  # no plant: the nodes are lost
    status = _ask(logic, b"\x19\x06" + U0111 + b"\x01")
    assert status == b"\x59\x06" + U0111 + b"\x2f\x01\x01"  # occurrence 1
    assert _ask(logic, b"\x19\x06" + U0111 + b"\x02") == b"\x59\x06" + U0111 + b"\x2f\x02\x00"  # aging 0
    assert _ask(logic, b"\x19\x04" + U0111 + b"\xff")[6:8] == b"\x01\x06"  # record 1 of six DIDs
    assert _ask(logic, b"\x19\x04\xc1\x11\x87\x01")[:6] == b"\x59\x04\xc1\x11\x87\x2f"
    assert _ask(logic, b"\x19\x01\x08") == b"\x59\x01\x7f\x01\x00\x07"  # seven confirmed: the lost nodes
    assert _ask(logic, b"\x2e\x12\x34\x00")[:2] == b"\x7f\x2e"
    _unlocked(logic)
    assert _ask(logic, b"\x2e\x12\x34\x00") == b"\x7f\x2e\x31"  # no such DID
    assert _ask(logic, b"\x85\x02\xff\xff\xff") == b"\xc5\x02"  # off, the option record "all"
    assert _ask(logic, b"\x14\xff\xff\xff") == b"\x7f\x14\x78"
    logic.on_tick(2)
    logic.on_tick(3)
    assert _ask(logic, b"\x19\x02\x01") == b"\x59\x02\x7f"  # setting off: nothing fails again
    assert _ask(logic, b"\x85\x01") == b"\xc5\x01"
    logic.on_tick(4)
    assert _ask(logic, b"\x19\x02\x01")[3:6] == b"\xd1\x00\x00"  # on: the driver's controls lost again


def test_frames_that_iso_tp_ignores_change_nothing(logic):
    assert _send(logic, bytes(12)) == []  # more than 8 bytes: no classical frame
    _send(logic, b"\x10\x0d\x22\xf1\x89\xf1\x82\xf1")  # six identification DIDs: 205 bytes to answer
    assert _send(logic, b"\x21\x97") == []  # a consecutive frame shorter than the 7 bytes it owes
    assert _send(logic, b"\x21\x97\xf1\x89\xf1\x82\xf1\x97")[0][:5] == b"\x10\xcd\x62\xf1\x89"  # after all
    assert _send(logic, b"\x30\x00") == []  # a flow control of 2 bytes: ignored, the response waits
    assert [f[0] for f in _send(logic, b"\x30\x00\xfa")] == [0x21]  # reserved STmin: 127 ms, one frame


def test_the_entry_points_guard_their_arguments(vcu_c):
    lib = ctypes.CDLL(str(vcu_c))
    lib.isotp_send.restype = ctypes.c_bool
    isotp = ctypes.create_string_buffer(1024)
    lib.isotp_init(isotp)
    assert not lib.isotp_send(isotp, b"", ctypes.c_uint16(0))
    assert not lib.isotp_send(isotp, bytes(257), ctypes.c_uint16(257))
    assert lib.isotp_send(isotp, bytes(256), ctypes.c_uint16(256))
    uds = ctypes.create_string_buffer(64)
    lib.uds_init(uds, ctypes.c_uint32(0))
    assert int.from_bytes(uds.raw[4:8], "little") != 0  # a zero seed start would give zero seeds forever


def test_a_request_while_the_memory_is_not_yet_stored_is_told_to_repeat(logic):
    """Between the 0x78 of a clear and the platform's store (here: not yet asked to store), busyRepeatRequest."""
    logic.receive(_frame(b"\x04\x14\xff\xff\xff"))
    assert [bytes(f.data[:4]) for f in logic._replies()] == [b"\x03\x7f\x14\x78"]
    logic.receive(_frame(b"\x02\x3e\x00"))
    assert [bytes(f.data[:4]) for f in logic._replies()] == [b"\x03\x7f\x3e\x21"]
    assert [bytes(f.data[:2]) for f in logic.replies()] == [b"\x01\x54"]  # stored: the clear's final answer
