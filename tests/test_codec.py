"""The plant side's cantools codec: strict on send, never raising on receive."""

from __future__ import annotations

import can
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dbc.codec import REJECTIONS, Codec, WireError
from dbc.codegen import dbc_hash
from firmware_model.wire_layout import MESSAGES

CMD = {"TrqCmd_Enable": 1, "TrqCmd_Mode": 1, "TrqCmd_Setpoint": 42.5}


def _rejections(codec: Codec) -> dict[str, int]:
    return {k: v for k, v in codec.rejected.items() if v}


def test_physical_values_round_trip_through_the_wire():
    tx, rx = Codec(), Codec()
    decoded = rx.decode(tx.encode("VCU_TRQ_CMD_RL", CMD))
    assert decoded is not None and decoded.name == "VCU_TRQ_CMD_RL"
    assert decoded.values["TrqCmd_Setpoint"] == pytest.approx(42.5)
    assert rx.accepted == 1 and not _rejections(rx)


def test_counter_advances_on_every_send_and_wraps_after_14():
    tx = Codec()
    counters = [tx.encode("VCU_TRQ_CMD_FL", CMD).data[1] & 0x0F for _ in range(17)]
    assert counters == [*range(15), 0, 1]


@pytest.mark.parametrize(
    ("values", "needle"),
    [
        ({**CMD, "TrqCmd_Setpoint": 200.5}, "smaller than or equal to 200"),
        ({**CMD, "TrqCmd_Setpoint": -250.0}, "greater than or equal to -200"),
        ({**CMD, "TrqCmd_Setpoint": float("nan")}, "not a finite number"),
        ({**CMD, "TrqCmd_Mode": 3}, "TrqCmd_Mode"),
        ({"TrqCmd_Enable": 1, "TrqCmd_Mode": 1}, "TrqCmd_Setpoint is missing"),
        ({**CMD, "Speed": 1.0}, "no signal Speed"),
    ],
)
def test_values_that_cannot_go_on_the_wire_raise_a_clear_error(values, needle):
    with pytest.raises(WireError, match=needle):
        Codec().encode("VCU_TRQ_CMD_FL", values)


def test_unknown_message_name_raises():
    with pytest.raises(WireError, match="no message 'VCU_FOO'"):
        Codec().encode("VCU_FOO", {})


def _frame(tx: Codec) -> can.Message:
    return tx.encode("VCU_TRQ_CMD_FL", CMD)


@pytest.mark.parametrize(
    ("mangle", "reason"),
    [
        (lambda m: can.Message(arbitration_id=0x7FF, data=m.data, is_extended_id=False), "unknown_id"),
        (lambda m: can.Message(arbitration_id=0xA0, data=m.data, is_extended_id=True), "unknown_id"),
        (lambda m: can.Message(arbitration_id=0xA0, data=bytes(m.data) + b"\0", is_extended_id=False), "wrong_dlc"),
        (lambda m: can.Message(arbitration_id=0xA0, data=bytes(m.data)[:3], is_extended_id=False), "wrong_dlc"),
        (
            lambda m: can.Message(arbitration_id=0xA0, data=bytes([m.data[0] ^ 1, *m.data[1:]]), is_extended_id=False),
            "bad_crc",
        ),
        (lambda m: can.Message(arbitration_id=0xA0, is_remote_frame=True, dlc=4, is_extended_id=False), "unknown_id"),
    ],
)
def test_a_bad_frame_is_counted_and_dropped(mangle, reason):
    tx, rx = Codec(), Codec()
    assert rx.decode(mangle(_frame(tx))) is None
    assert _rejections(rx) == {reason: 1}


def test_a_repeated_or_jumping_counter_is_rejected():
    tx, rx = Codec(), Codec()
    first = _frame(tx)
    assert rx.decode(first) is not None
    assert rx.decode(first) is None  # repeat
    for _ in range(3):
        _frame(tx)  # three frames lost: a jump of 4
    assert rx.decode(_frame(tx)) is None
    assert rx.decode(_frame(tx)) is not None  # back in sequence
    assert _rejections(rx) == {"counter_repeat": 1, "counter_jump": 1}


@pytest.mark.parametrize(("max_delta", "accepted"), [(1, False), (2, True)])
def test_the_receivers_counter_tolerance_is_the_one_it_is_given(max_delta, accepted):
    """A jump of 2 (one frame lost): E2E Profile 1's MaxDeltaCounter 2 accepts it, a receiver made with 1 does not."""
    tx, rx = Codec(), Codec(max_delta=max_delta)
    assert rx.decode(_frame(tx)) is not None
    _frame(tx)  # lost
    assert (rx.decode(_frame(tx)) is not None) == accepted


def test_a_value_outside_its_dbc_range_is_rejected_on_receive():
    from firmware_model.wire_codec import CODECS

    frame = CODECS[0xA0].pack(0, 1, 1, 32000)  # 320 Nm, the DBC allows 200
    rx = Codec()
    assert rx.decode(can.Message(arbitration_id=0xA0, data=frame, is_extended_id=False)) is None
    assert _rejections(rx) == {"out_of_range": 1}


@settings(max_examples=2000)
@given(
    frame_id=st.one_of(st.sampled_from(sorted(MESSAGES)), st.integers(0, 0x7FF)),
    data=st.binary(max_size=8),
    extended=st.booleans(),
)
def test_the_receive_path_never_raises_on_random_frames(frame_id, data, extended):
    rx = Codec()
    msg = can.Message(arbitration_id=frame_id, data=data, is_extended_id=extended)
    result = rx.decode(msg)
    assert (result is None) == (sum(rx.rejected.values()) == 1)
    assert set(rx.rejected) == set(REJECTIONS)


def test_dbc_hash_names_the_source_of_the_generated_code():
    from firmware_model import wire_layout

    assert dbc_hash() in wire_layout.__doc__
