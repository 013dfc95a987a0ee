"""The ECU's ISO-TP (ISO 15765-2:2016) frame by frame: what it sends to a tester that breaks the rules, and to one
that keeps them with any block size and STmin (can-isotp as the tester, reassembling what the ECU segments).
Raw frames are written here from the standard's PCI layouts."""

from __future__ import annotations

import can
import pytest

from tests.ecu_node import Ecu
from tests.uds_tester import FUNCTIONAL, REQUEST, RESPONSE, open_tester, raw

PAD = 0xCC
ALL_DIDS = [0xF189, 0xF182, 0xF197, 0x0100, 0x0101, 0x0102, 0x0103, 0x0104, 0x0105, 0x0106]
LONG_REQUEST = bytes([0x22, *b"".join(d.to_bytes(2, "big") for d in ALL_DIDS)])  # 21 bytes: FF + 3 CFs
LONG_RESPONSE = 1 + 2 * 10 + 3 * 32 + 4 + 16 + 3 * 4 + 2  # 151 bytes: FF + 21 CFs


class Wire:
    """A tester writing raw CAN frames; `frames()` the ECU's answers on DIAG_RESPONSE since the last call."""

    def __init__(self, channel: str) -> None:
        self.bus = can.Bus(interface="virtual", channel=channel)
        self.bus.set_filters([{"can_id": RESPONSE, "can_mask": 0x7FF}])

    def send(self, data: bytes, can_id: int = REQUEST) -> None:
        self.bus.send(can.Message(arbitration_id=can_id, data=data, is_extended_id=False))

    def frames(self, timeout_s: float = 0.3) -> list[bytes]:
        out = []
        while (msg := self.bus.recv(timeout_s)) is not None:
            assert msg.dlc == 8  # every frame padded to 8 bytes
            out.append(bytes(msg.data))
        return out


@pytest.fixture
def ecu(vcu_c, request):
    e = Ecu(vcu_c, f"isotp-{request.node.name}")
    yield e
    e.close()


@pytest.fixture
def wire(ecu, request):
    w = Wire(f"isotp-{request.node.name}")
    yield w
    w.bus.shutdown()


def _pad(*data: int) -> bytes:
    return bytes(data) + bytes([PAD] * (8 - len(data)))


def test_a_multi_frame_request_gets_flow_control_then_a_segmented_response(wire):
    wire.send(bytes([0x10, len(LONG_REQUEST), *LONG_REQUEST[:6]]))
    assert wire.frames() == [_pad(0x30, 0x00, 0x00)]  # CTS, no further FC, STmin 0
    for sn, at in ((1, 6), (2, 13), (3, 20)):
        wire.send(bytes([0x20 | sn, *LONG_REQUEST[at : at + 7]]))
    first = wire.frames()
    assert first == [bytes([0x10 | (LONG_RESPONSE >> 8), LONG_RESPONSE & 0xFF, 0x62, 0xF1, 0x89, *b"shu"])]
    wire.send(_pad(0x30, 0x00, 0x00))
    consecutive = wire.frames()
    assert [f[0] for f in consecutive] == [0x20 | (k & 0xF) for k in range(1, 9)]  # at most 8 in a row


def test_a_first_frame_announcing_more_than_the_buffer_gets_overflow(wire):
    wire.send(bytes([0x10, 65, 0x22, 0xF1, 0x89, 0xF1, 0x82, 0xF1]))
    assert wire.frames() == [_pad(0x32, 0x00, 0x00)]
    wire.send(bytes([0x10, 0x00, 0x00, 0x00, 0x00, 0x20, 0x22, 0xF1]))  # the 32-bit escape length
    assert wire.frames() == [_pad(0x32, 0x00, 0x00)]
    wire.send(bytes([0x10, 0x07, 0x22, 0xF1, 0x89, 0xF1, 0x82, 0xF1]))  # 7 bytes fit a single frame: ignored
    assert wire.frames() == []


def test_a_consecutive_frame_out_of_sequence_abandons_the_request(wire):
    wire.send(bytes([0x10, len(LONG_REQUEST), *LONG_REQUEST[:6]]))
    wire.frames()
    wire.send(bytes([0x21, *LONG_REQUEST[6:13]]))
    wire.send(bytes([0x23, *LONG_REQUEST[13:20]]))  # 2 skipped
    wire.send(bytes([0x22, *LONG_REQUEST[13:20]]))
    wire.send(bytes([0x23, *LONG_REQUEST[20:21]]))
    assert wire.frames() == []


def test_frames_shorter_than_their_pci_says_are_ignored(wire):
    wire.send(bytes([0x05, 0x22, 0xF1]))  # says 5 bytes, carries 2
    wire.send(bytes([0x10, 0x15, 0x22]))  # a first frame of 3 bytes
    wire.send(bytes([0x00]))  # a single frame of length 0
    wire.send(bytes([0x08, 0x22, 0xF1, 0x89, 0, 0, 0, 0]))  # length 8: no classical single frame
    wire.send(b"")
    assert wire.frames() == []
    wire.send(bytes([0x02, 0x3E, 0x00]))  # a short single frame that is whole is fine
    assert wire.frames() == [_pad(0x02, 0x7E, 0x00)]


def test_a_new_single_frame_interrupts_a_request_being_received(wire):
    wire.send(bytes([0x10, len(LONG_REQUEST), *LONG_REQUEST[:6]]))
    wire.frames()
    wire.send(bytes([0x21, *LONG_REQUEST[6:13]]))
    wire.send(_pad(0x02, 0x3E, 0x00))
    assert wire.frames() == [_pad(0x02, 0x7E, 0x00)]
    wire.send(bytes([0x22, *LONG_REQUEST[13:20]]))  # the rest of the abandoned one
    wire.send(bytes([0x23, *LONG_REQUEST[20:21]]))
    assert wire.frames() == []


def test_a_reception_waits_one_second_for_its_next_consecutive_frame(wire, ecu):
    for steps, answered in ((99, True), (100, False)):
        wire.send(bytes([0x10, len(LONG_REQUEST), *LONG_REQUEST[:6]]))
        wire.frames()
        ecu.step(steps)
        for sn, at in ((1, 6), (2, 13), (3, 20)):
            wire.send(bytes([0x20 | sn, *LONG_REQUEST[at : at + 7]]))
        assert bool(wire.frames()) == answered, steps  # N_Cr: 1 s, 100 steps


def _first_of_long_response(wire: Wire) -> None:
    wire.send(bytes([0x10, len(LONG_REQUEST), *LONG_REQUEST[:6]]))
    wire.frames()
    for sn, at in ((1, 6), (2, 13), (3, 20)):
        wire.send(bytes([0x20 | sn, *LONG_REQUEST[at : at + 7]]))
    assert wire.frames()[0][0] == 0x10


def test_the_ecu_keeps_the_testers_block_size_and_stmin(wire, ecu):
    _first_of_long_response(wire)
    wire.send(_pad(0x30, 2, 25))  # blocks of 2, 25 ms apart: every third step
    seen = [(0, f[0]) for f in wire.frames()]
    for k in range(1, 7):
        ecu.step()
        seen += [(k, f[0]) for f in wire.frames(0.05)]
    assert seen == [(0, 0x21), (3, 0x22)]  # then the block is over: the ECU waits for the next FC
    wire.send(_pad(0x30, 0, 0xF5))  # the rest, 500 us apart: at once (eight in a row, the rest at the next step)
    assert [f[0] for f in wire.frames()] == [0x20 | (k & 0xF) for k in range(3, 11)]


@pytest.mark.parametrize(("fs", "sent"), [(0x31, 0), (0x32, 0), (0x35, 0)])
def test_flow_control_wait_holds_and_overflow_or_an_invalid_status_abandons(wire, ecu, fs, sent):
    _first_of_long_response(wire)
    wire.send(_pad(fs, 0, 0))
    wire.send(_pad(0x30, 0, 0))
    assert len(wire.frames()) == (8 if fs == 0x31 else sent)  # after WAIT a CTS sends; after 0x32 / 0x35 nothing


def test_a_response_waits_one_second_for_flow_control_and_nine_waits_abandon_it(wire, ecu):
    _first_of_long_response(wire)
    ecu.step(100)  # N_Bs
    wire.send(_pad(0x30, 0, 0))
    assert wire.frames() == []
    _first_of_long_response(wire)
    for _ in range(9):
        wire.send(_pad(0x31, 0, 0))
    wire.send(_pad(0x30, 0, 0))
    assert wire.frames() == []


def test_functional_addressing_takes_single_frames_only(wire):
    wire.send(bytes([0x10, len(LONG_REQUEST), *LONG_REQUEST[:6]]), FUNCTIONAL)
    assert wire.frames() == []
    wire.send(_pad(0x02, 0x3E, 0x00), FUNCTIONAL)
    assert wire.frames() == [_pad(0x02, 0x7E, 0x00)]


@pytest.mark.parametrize(("blocksize", "stmin"), [(0, 0), (1, 0), (3, 5), (8, 0xF3), (0, 0x80)])
def test_can_isotp_reassembles_the_long_response_at_any_block_size_and_stmin(ecu, request, blocksize, stmin):
    bus = can.Bus(interface="virtual", channel=f"isotp-{request.node.name}")
    ecu.run()
    with open_tester(bus, blocksize=blocksize, stmin=stmin) as (_, conn):
        response = raw(conn, LONG_REQUEST, timeout_s=10.0)
    bus.shutdown()
    assert response is not None and len(response) == LONG_RESPONSE and response[:3] == b"\x62\xf1\x89"
