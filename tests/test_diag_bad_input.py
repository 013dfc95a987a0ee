"""Random frames on the diagnostic IDs, among the bench's seeded traffic (faults and all): the host C ECU never
crashes, its control frames are those of a twin that heard no diagnostic frame, and its DTC memory is the twin's
unless the tester (by chance) reset the ECU, cleared DTCs or switched DTC setting off and the ECU said yes."""

from __future__ import annotations

import ctypes

import can
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from firmware_model.config import VDCLINK
from hil.ecu.host_c import CEcuLogic
from tests.uds_tester import FUNCTIONAL, REQUEST, RESPONSE
from tests.vcu_inputs import frame_steps

STEPS = 60
STATE_CHANGING = {0x51, 0x54, 0xC5}  # positive ECUReset, ClearDiagnosticInformation, ControlDTCSetting

raw_frame = st.binary(min_size=0, max_size=8)
single_frame = st.binary(min_size=1, max_size=7).map(lambda p: bytes([len(p), *p]))  # reaches the UDS server
uds_frame = st.sampled_from([b"\x02\x10\x03", b"\x02\x10\x01", b"\x02\x27\x01", b"\x02\x3e\x00",
                             b"\x04\x14\xff\xff\xff", b"\x02\x85\x02", b"\x02\x11\x01", b"\x03\x19\x02\xff",
                             b"\x10\x10\x22\xf1\x89\xf1\x82\xf1",
                             b"\x30\x00\x00", b"\x21\x97\x01\x00", b"\x32\x00\x00"])  # fmt: skip
diag_frame = st.tuples(st.sampled_from([REQUEST, REQUEST, FUNCTIONAL]), raw_frame | single_frame | uds_frame)
schedule = st.lists(st.tuples(st.integers(0, STEPS - 1), diag_frame), max_size=80)


def _state_changing(frames: list[can.Message]) -> bool:
    """Whether the ECU said yes to an ECUReset, a ClearDiagnosticInformation (its 0x78 says it has begun) or a
    ControlDTCSetting."""
    for f in frames:
        if f.arbitration_id == RESPONSE and f.data[0] >> 4 in (0, 1):
            payload = bytes(f.data[1:] if f.data[0] >> 4 == 0 else f.data[2:])
            if payload[0] in STATE_CHANGING or payload[:3] == b"\x7f\x14\x78":
                return True
    return False


def _ask(logic: CEcuLogic, request: bytes) -> bytes:
    """A single-frame request straight into the logic, its (possibly segmented) response reassembled."""
    logic.receive(can.Message(arbitration_id=REQUEST, data=bytes([len(request), *request]), is_extended_id=False))
    frames = logic.replies()
    if frames[0].data[0] >> 4 == 0:
        return bytes(frames[0].data[1 : 1 + frames[0].data[0]])
    n = (frames[0].data[0] & 0xF) << 8 | frames[0].data[1]
    logic.receive(can.Message(arbitration_id=REQUEST, data=b"\x30\x00\x00", is_extended_id=False))
    body = bytes(frames[0].data[2:]) + b"".join(bytes(f.data[1:]) for f in logic.replies())
    return body[:n]


def _memory(logic: CEcuLogic) -> list[bytes]:
    """The DTC memory as a tester reads it: every DTC's status, snapshot and extended data."""
    dtcs = _ask(logic, b"\x19\x0a")[3:]
    out = [dtcs]
    for i in range(0, len(dtcs), 4):
        dtc = dtcs[i : i + 3]
        out += [_ask(logic, b"\x19\x04" + dtc + b"\xff"), _ask(logic, b"\x19\x06" + dtc + b"\xff")]
    return out


@settings(max_examples=60, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 2**16), diag=schedule)
def test_random_diagnostic_frames_never_change_the_control_frames_nor_lose_a_dtc(vcu_c, seed, diag):
    lib = ctypes.CDLL(str(vcu_c))
    heard, twin = CEcuLogic(lib, VDCLINK), CEcuLogic(lib, VDCLINK)
    changed = False
    for k, frames in enumerate(frame_steps(seed, STEPS)):
        for can_id, data in (d for step, d in diag if step == k):
            heard.receive(can.Message(arbitration_id=can_id, data=data, is_extended_id=False))
            changed |= _state_changing(heard.replies())
        outs = []
        for logic in (heard, twin):
            out = []
            for msg in frames:
                tick = logic.receive(msg)
                if tick >= 0:
                    out += logic.on_tick(tick)
            outs.append(out)
        changed |= _state_changing(outs[0])
        control = [[(f.arbitration_id, bytes(f.data)) for f in out if f.arbitration_id != RESPONSE] for out in outs]
        if not changed:
            assert control[0] == control[1], k
    heard.receive(can.Message(arbitration_id=REQUEST, data=b"\x02\x10\x01", is_extended_id=False))
    heard.replies()  # the default session (a multi-frame answer in flight, abandoned)
    if not changed:
        assert _memory(heard) == _memory(twin)
