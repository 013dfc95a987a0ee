"""The CAN FD bus's load (dbc/busload.py) against a count of the bits of real frames: each frame of an FD run's log
built bit by bit as ISO 11898-1:2015 lays it out, stuffed, and its bits counted in each phase."""

from __future__ import annotations

import random

import can
import pytest

from dbc import BITRATE, DATA_BITRATE, busload, fd
from firmware_model.calibration import CALIBRATION
from firmware_model.config import VDCLINK
from firmware_model.vcu import Vcu
from hil.bench.bus_config import BusConfig
from hil.bench.run import run_in_process
from plant.params import DEFAULT
from tests.vcu_inputs import TEST_KEYS

FD_LENGTHS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64)  # DLC code 0..15


def _bits(value: int, n: int) -> list[int]:
    return [(value >> (n - 1 - i)) & 1 for i in range(n)]


def counted_bits(frame_id: int, data: bytes) -> tuple[int, int]:
    """(nominal, data-phase) bits of one base-format CAN FD frame with BRS, counted on its bit sequence: SOF, ID,
    RRS, IDE, FDF, res, BRS at the nominal rate; ESI, DLC, data dynamically stuffed (a stuff bit after five equal
    bits, itself the first of the next run; one after BRS still at the nominal rate); stuff count (4), CRC (17 or
    21) and their fixed stuff bits (one before, one after each fourth bit); then CRC delimiter, ACK, EOF and
    intermission at the nominal rate."""
    head = [0, *_bits(frame_id, 11), 0, 0, 1, 0, 1]  # SOF, ID, RRS, IDE, FDF=1 (recessive), res, BRS=1
    body = [0, *_bits(FD_LENGTHS.index(len(data)), 4), *(b for byte in data for b in _bits(byte, 8))]
    nominal, data_phase, last, run = 0, 0, None, 0
    for i, bit in enumerate(head + body):
        in_head = i < len(head)
        nominal, data_phase = (nominal + 1, data_phase) if in_head else (nominal, data_phase + 1)
        run = run + 1 if bit == last else 1
        last = bit
        if run == 5:  # the stuff bit: opposite, and the first of a new run
            nominal, data_phase = (nominal + 1, data_phase) if in_head else (nominal, data_phase + 1)
            last, run = 1 - bit, 1
    crc = 17 if len(data) <= 16 else 21
    fixed = 1 + (4 + crc - 1) // 4
    return nominal + 13, data_phase + 4 + crc + fixed


def stuffing_payload(frame_id: int, n: int) -> bytes:
    """The payload that makes the most stuff bits after this ID and length: each data bit the last bit on the
    wire (a stuff bit included), so that every run reaches five."""
    head = [0, *_bits(frame_id, 11), 0, 0, 1, 0, 1, 0, *_bits(FD_LENGTHS.index(n), 4)]
    last, run = None, 0
    for bit in head:
        run, last = (run + 1 if bit == last else 1), bit
        if run == 5:
            last, run = 1 - bit, 1
    out = []
    for _ in range(8 * n):
        out.append(last)
        run += 1
        if run == 5:
            last, run = 1 - last, 1
    return bytes(int("".join(map(str, out[i : i + 8])), 2) for i in range(0, len(out), 8))


@pytest.mark.parametrize("n", FD_LENGTHS)
def test_no_frame_needs_more_bits_than_the_worst_case_and_some_need_nearly_all(n):
    rng = random.Random(n)
    worst = busload.fd_worst_case_frame_bits(n)
    seen = [counted_bits(rng.randrange(0x800), rng.randbytes(n)) for _ in range(300)]
    seen += [counted_bits(fid, stuffing_payload(fid, n)) for fid in range(0x800)]
    assert all(nominal <= worst[0] and data <= worst[1] for nominal, data in seen), (worst, max(seen))
    # the bound is reached but for what the fixed bits of ESI and DLC allow
    assert max(data for _, data in seen) >= worst[1] - 2, (worst, max(seen))


def test_the_fd_buss_load_bounds_the_load_its_frames_put_on_the_wire(manhattan, loss_map, tmp_path):
    log = tmp_path / "fd.blf"
    seconds = 5.0
    run_in_process(manhattan.truncated(seconds), "vdclink", Vcu(CALIBRATION, VDCLINK), "fixed", DEFAULT, loss_map,
                   bus=BusConfig(fd=True), secoc_keys=TEST_KEYS, log_path=log)  # fmt: skip
    busy_s = 0.0
    for msg in can.LogReader(str(log)):
        if msg.arbitration_id >= 0x7F0:  # the lockstep clock's frames: the bench's, not in the load
            continue
        nominal, data = counted_bits(msg.arbitration_id, bytes(msg.data))
        busy_s += nominal / BITRATE + data / DATA_BITRATE
    measured_pct = 100.0 * busy_s / seconds
    predicted_pct = busload.total_load_pct(fd.database())
    assert 0.8 * predicted_pct < measured_pct <= predicted_pct  # real payloads stuff less than the worst case
    assert predicted_pct < busload.total_load_pct()  # the FD bus with SecOC is less loaded than the classical
