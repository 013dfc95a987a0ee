"""The ECU's XCP slave's dynamic DAQ against pyxcp (twelve measurements at the 10 ms event, none lost or repeated,
every value and timestamp), the allocation's order and pools with the standard's error codes, and random frames
that must not write what they may not (hypothesis)."""

from __future__ import annotations

import logging
import time

import can
from hypothesis import given
from hypothesis import strategies as st
from pyxcp.daq_stim import DaqList, DaqOnlinePolicy
from pyxcp.master import Master

from tests.xcp_slave import CAL, IDS, MEAS, SECRETS, Frame, Slave, config, key_of

# twelve measurements of every integer type, placed so that they need several ODTs
MEASUREMENTS = [
    ("u8_a", MEAS + 0, "U8"), ("u8_b", MEAS + 1, "U8"), ("u16_a", MEAS + 2, "U16"), ("i16_a", MEAS + 4, "I16"),
    ("u32_a", MEAS + 8, "U32"), ("i32_a", MEAS + 12, "I32"), ("u16_b", MEAS + 16, "U16"), ("i8_a", MEAS + 18, "I8"),
    ("u32_b", MEAS + 20, "U32"), ("i16_b", MEAS + 24, "I16"), ("u8_c", MEAS + 26, "U8"), ("cal_u8", CAL + 0, "U8"),
]  # fmt: skip
SIZES = {"U8": 1, "I8": 1, "U16": 2, "I16": 2, "U32": 4, "I32": 4}


def _values(k: int) -> dict[str, int]:
    """What the measurement area holds at event k: every field a different function of k, signed ones negative."""
    return {"u8_a": k & 0xFF, "u8_b": (255 - k) & 0xFF, "u16_a": (k * 251) & 0xFFFF, "i16_a": -k * 7,
            "u32_a": (k * 2654435761) & 0xFFFFFFFF, "i32_a": -k * 100003, "u16_b": (k * 3) & 0xFFFF,
            "i8_a": -(k % 128), "u32_b": k << 20, "i16_b": k * 11 - 3000, "u8_c": (k * 13) & 0xFF,
            "cal_u8": 50}  # fmt: skip


def _write(xcp_slave: Slave, values: dict[str, int]) -> None:
    area = xcp_slave.lib.t_meas().contents
    for name, address, kind in MEASUREMENTS:
        if address >= CAL:
            continue
        raw = values[name].to_bytes(SIZES[kind], "little", signed=kind.startswith("I"))
        area[address - MEAS : address - MEAS + len(raw)] = list(raw)


class Collect(DaqOnlinePolicy):
    def initialize(self):
        self.rows = []

    def on_daq_list(self, daq_list, ts0, ts1, payload):
        self.rows.append((ts1, list(payload)))


def test_a_daq_list_of_twelve_measurements_gives_every_event_once_with_its_values_and_timestamp(xcp_slave):
    policy = Collect([DaqList(name="vcu", event_num=0, stim=False, enable_timestamps=True,
                              measurements=[(n, a, 0, t) for n, a, t in MEASUREMENTS], priority=0, prescaler=1)],
                     logger=logging.getLogger("daq"))  # fmt: skip
    policy.pid_off = False
    bus = can.Bus(interface="virtual", channel=xcp_slave.channel)
    events = 300  # 3 s of the 10 ms event
    with Master("can", config=config(), policy=policy, transport_layer_interface=bus) as x:
        x.connect()
        x.cond_unlock("daq")
        policy.setup()
        policy.start()
        assert x.getStatus().sessionStatus.daqRunning
        for k in range(events):
            _write(xcp_slave, _values(k))
            xcp_slave.event()
            deadline = time.monotonic() + 2.0
            while len(policy.rows) <= k and time.monotonic() < deadline:
                time.sleep(0.0005)
        policy.stop()
    bus.shutdown()
    headers = [name for name, _ in policy.daq_lists[0].headers]
    assert sorted(headers) == sorted(n for n, _, _ in MEASUREMENTS)
    assert len(policy.rows) == events  # none lost, none repeated
    for k, (ts1, payload) in enumerate(policy.rows):
        assert ts1 == k * 10_000_000  # the event's count in 10 ms ticks, in ns
        assert dict(zip(headers, payload, strict=True)) == _values(k), k


def _cmd(xcp_slave: Slave, *data: int) -> bytes:
    return xcp_slave.command(bytes(data))


def _unlocked(xcp_slave: Slave, resource: int) -> None:
    assert _cmd(xcp_slave, 0xFF, 0)[0] == 0xFF
    seed = _cmd(xcp_slave, 0xF8, 0, resource)
    key = key_of(int.from_bytes(seed[2:6], "little"), SECRETS[0] if resource == 1 else SECRETS[1])
    assert _cmd(xcp_slave, 0xF7, 4, *key.to_bytes(4, "little"))[0] == 0xFF


def test_daq_allocation_keeps_the_standards_order_and_its_pools(xcp_slave):
    _unlocked(xcp_slave, 0x04)
    err = bytes([0xFE])
    assert _cmd(xcp_slave, 0xD5, 0, 1, 0) == err + b"\x29"  # ALLOC_DAQ before FREE_DAQ: ERR_SEQUENCE
    assert _cmd(xcp_slave, 0xD6) == b"\xff"
    assert _cmd(xcp_slave, 0xD4, 0, 0, 0, 1) == err + b"\x29"  # ALLOC_ODT before ALLOC_DAQ
    assert _cmd(xcp_slave, 0xD5, 0, 5, 0) == err + b"\x30"  # five lists of four: ERR_MEMORY_OVERFLOW
    assert _cmd(xcp_slave, 0xD5, 0, 2, 0) == b"\xff"
    assert _cmd(xcp_slave, 0xD4, 0, 2, 0, 1) == err + b"\x22"  # list 2 of 2
    assert _cmd(xcp_slave, 0xD4, 0, 0, 0, 25) == err + b"\x30"  # 25 ODTs of 24
    assert _cmd(xcp_slave, 0xD4, 0, 0, 0, 20) == b"\xff"
    assert _cmd(xcp_slave, 0xD4, 0, 1, 0, 5) == err + b"\x30"  # 20 + 5
    assert _cmd(xcp_slave, 0xD3, 0, 0, 0, 0, 97) == err + b"\x30"  # 97 entries of 96
    assert _cmd(xcp_slave, 0xD3, 0, 0, 0, 0, 2) == b"\xff"
    assert _cmd(xcp_slave, 0xD5, 0, 1, 0) == err + b"\x29"  # ALLOC_DAQ after ALLOC_ODT_ENTRY
    assert _cmd(xcp_slave, 0xE2, 0, 0, 0, 0, 2) == err + b"\x22"  # SET_DAQ_PTR past the entries
    assert _cmd(xcp_slave, 0xE2, 0, 0, 0, 0, 0) == b"\xff"
    assert _cmd(xcp_slave, 0xE1, 0xFF, 4, 0, 0, 0, 0, 0) == err + b"\x24"  # WRITE_DAQ of address 0: no memory
    assert _cmd(xcp_slave, 0xE1, 0xFF, 5, 0, 0, 0, 1, 0) == err + b"\x22"  # 5 bytes: above the entry size
    assert _cmd(xcp_slave, 0xE1, 0x00, 1, 0, 0, 0, 1, 0) == err + b"\x22"  # a bit entry
    assert _cmd(xcp_slave, 0xE1, 0xFF, 4, 0, 0, 0, 1, 0) == b"\xff"
    assert _cmd(xcp_slave, 0xE1, 0xFF, 4, 0, 4, 0, 1, 0) == err + b"\x2a"  # 8 bytes in one ODT: ERR_DAQ_CONFIG
    assert _cmd(xcp_slave, 0xE1, 0xFF, 3, 0, 4, 0, 1, 0) == b"\xff"
    assert _cmd(xcp_slave, 0xE1, 0xFF, 1, 0, 8, 0, 1, 0) == err + b"\x22"  # the ODT's two entries are written
    assert _cmd(xcp_slave, 0xE0, 0x10, 0, 0, 0, 0, 1, 0) == err + b"\x2a"  # a timestamp leaves 7 - 4 bytes
    assert _cmd(xcp_slave, 0xE0, 0x20, 0, 0, 0, 0, 1, 0) == err + b"\x27"  # PID_OFF: not supported
    assert _cmd(xcp_slave, 0xE0, 0x00, 0, 0, 1, 0, 1, 0) == err + b"\x22"  # event 1: there is one, event 0
    assert _cmd(xcp_slave, 0xE0, 0x00, 0, 0, 0, 0, 0, 0) == err + b"\x22"  # prescaler 0
    assert _cmd(xcp_slave, 0xE0, 0x00, 0, 0, 0, 0, 2, 0) == b"\xff"
    assert _cmd(xcp_slave, 0xDE, 1, 1, 0) == err + b"\x2a"  # list 1 has no ODT
    assert _cmd(xcp_slave, 0xDE, 1, 0, 0) == bytes([0xFF, 0])  # started, first PID 0
    assert _cmd(xcp_slave, 0xE2, 0, 0, 0, 0, 0) == err + b"\x11"  # ERR_DAQ_ACTIVE
    out = (Frame * 24)()
    assert [xcp_slave.lib.t_event(out) for _ in range(4)] == [0, 20, 0, 20]  # prescaler 2: every other event
    assert _cmd(xcp_slave, 0xDD, 0) == b"\xff"  # stop all
    assert xcp_slave.lib.t_event(out) == 0


_PIDS = [0xFF, 0xFE, 0xFD, 0xFC, 0xFB, 0xFA, 0xF8, 0xF7, 0xF5, 0xF4, 0xF3, 0xF0, 0xEB, 0xEA, 0xE4, *range(0xD3, 0xE3)]
_ADDRESS = st.sampled_from([MEAS, CAL, IDS, 0, 0xFFFFFFFF]).flatmap(
    lambda base: st.integers(-8, 72).map(lambda off: (base + off) & 0xFFFFFFFF)
)
# commands of the slave with random arguments, SET_MTA near the map's edges, and plain noise
_FRAME = st.one_of(
    st.binary(min_size=0, max_size=8),
    st.tuples(st.sampled_from(_PIDS), st.binary(max_size=7)).map(lambda t: bytes([t[0]]) + t[1]),
    _ADDRESS.map(lambda a: bytes([0xF6, 0, 0, 0]) + a.to_bytes(4, "little")),
)


@given(st.lists(_FRAME, max_size=80), st.booleans())
def test_random_frames_on_the_xcp_id_never_write_what_they_may_not(xcp_lib, frames, unlock):
    """Whatever arrives (unlocked or not): the measurement area and the reference page never change, the working
    page changes only inside its parameters and every parameter stays within its limits; no frame is answered
    with more than 8 bytes; UBSan (the build's) reports nothing."""
    node = Slave(xcp_lib, seed=99)
    meas, reference = bytes(xcp_lib.t_meas().contents), bytes(xcp_lib.t_reference().contents)
    if unlock:
        _unlocked(node, 0x01)
        _unlocked(node, 0x04)
        _cmd(node, 0xEB, 0x83, 0, 1)
    for data in frames:
        answer = node.command(data)
        assert answer is None or 1 <= len(answer) <= 8
        out = (Frame * 24)()
        assert xcp_lib.t_event(out) <= 24
    working = bytes(xcp_lib.t_working().contents)
    assert bytes(xcp_lib.t_meas().contents) == meas and bytes(xcp_lib.t_reference().contents) == reference
    owned = {0, 2, 3, 4, 5, *range(8, 13), *range(16, 32)}
    assert all(working[i] == reference[i] for i in range(64) if i not in owned)
    assert 0 <= working[0] <= 100
    assert -1000 <= int.from_bytes(working[2:4], "little", signed=True) <= 1000
    assert -100000 <= int.from_bytes(working[8:12], "little", signed=True) <= 100000
    assert -50 <= int.from_bytes(working[12:13], "little", signed=True) <= 50
    assert all(0 <= b <= 200 for b in working[16:32])


def test_disconnect_stops_every_daq_list_and_free_daq_frees_them(xcp_slave):
    _unlocked(xcp_slave, 0x04)
    for cmd in ((0xD6,), (0xD5, 0, 1, 0), (0xD4, 0, 0, 0, 1), (0xD3, 0, 0, 0, 0, 1), (0xE2, 0, 0, 0, 0, 0),
                (0xE1, 0xFF, 1, 0, 0, 0, 1, 0), (0xDE, 1, 0, 0)):  # fmt: skip
        assert _cmd(xcp_slave, *cmd)[0] == 0xFF, cmd
    out = (Frame * 24)()
    assert xcp_slave.lib.t_event(out) == 1
    assert _cmd(xcp_slave, 0xFE) == b"\xff"  # DISCONNECT
    assert xcp_slave.lib.t_event(out) == 0
    _unlocked(xcp_slave, 0x04)
    assert _cmd(xcp_slave, 0xDE, 1, 0, 0)[0] == 0xFF  # the configuration is kept: it starts again
    assert xcp_slave.lib.t_event(out) == 1
    assert _cmd(xcp_slave, 0xD6) == b"\xff"  # FREE_DAQ
    assert xcp_slave.lib.t_event(out) == 0
    assert _cmd(xcp_slave, 0xDE, 1, 0, 0) == b"\xfe\x22"  # no list left
