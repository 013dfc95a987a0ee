"""The DBC: loads cleanly, follows the project's conventions, fits the bus."""

from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path

import cantools
import pytest

from dbc import busload, codegen, conventions, database, dbc_text, signal_messages, transport_ids, transport_protocol

ROOT = Path(__file__).resolve().parents[1]


def test_dbc_loads_strictly_without_a_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        db = cantools.database.load_string(dbc_text(), database_format="dbc", strict=True)
    assert len(db.messages) == 19  # 12 of the vehicle, 2 of XCP, 3 of UDS, 2 of the lockstep clock


def test_cantools_dump_prints_no_warning():
    proc = subprocess.run(
        [sys.executable, "-m", "cantools", "dump", str(ROOT / "dbc" / "shuttle.dbc")],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0 and proc.stderr == ""
    assert "VCU_TRQ_CMD_FL" in proc.stdout


def test_every_message_follows_the_e2e_and_layout_conventions():
    conventions.check(database())  # raises on any breach


@pytest.mark.parametrize("message", [m.name for m in database().messages])
def test_every_message_has_cycle_time_nodes_units_and_a_comment(message):
    m = database().get_message_by_name(message)
    # a cyclic message has its cycle time; one sent on an event (the lockstep ticks) has none to contradict it
    assert m.cycle_time in (10, 100) if m.send_type == "Cyclic" else (m.send_type, m.cycle_time) == ("OnEvent", None)
    assert m.senders and all(s.receivers for s in m.signals)
    assert m.comment
    for s in m.signals[2:]:
        if s.scale != 1 and s.choices is None:
            assert s.unit, f"{s.name} has a scale but no unit"


@pytest.mark.parametrize("message", [m.name for m in database().messages])
def test_every_signal_has_a_comment_and_every_boolean_or_enum_a_value_table(message):
    m = database().get_message_by_name(message)
    for s in m.signals:
        assert s.comment, f"{m.name}.{s.name}: no comment"
        if s.length == 1:
            assert s.choices is not None and set(s.choices) == {0, 1}, f"{m.name}.{s.name}: a boolean without VAL_"
        if s.name.endswith(("_Mode", "_State", "_Strategy")):
            assert s.choices is not None and set(s.choices) == set(range(int(s.maximum) + 1)), f"{m.name}.{s.name}"


def test_the_lockstep_ticks_name_their_reserved_values():
    from hil.bench.clock import END, START

    db = database()
    assert db.get_message_by_name("HIL_TICK").get_signal_by_name("Hil_Tick").choices == {START: "START", END: "END"}
    assert dict(db.get_message_by_name("HIL_TICK_ACK").get_signal_by_name("HilAck_Tick").choices) == {START: "START"}


def test_cantools_decodes_each_vcu_fault_flag_by_name_from_the_fault_word():
    from firmware_model import config as c
    from firmware_model.io import Outputs
    from firmware_model.tx_map import fault_word, status_payload
    from firmware_model.wire_codec import pack_vcu_status, unpack_vcu_status

    word = c.FLT_BMS_STALE | c.FLT_CRC | c.FLT_VDC_PLAUSIBILITY
    out = Outputs(vcu_mode=c.DEGRADED, strategy=2, gamma=30, fault_flags=word, vdc_used=8000)
    data = bytes(pack_vcu_status(3, *status_payload(out)))
    decoded = database().decode_message("VCU_STATUS", data, decode_choices=False)
    flags = {k for k, v in decoded.items() if k.startswith("Vcu_Flt") and v}
    assert flags == {"Vcu_FltBmsStale", "Vcu_FltCrcError", "Vcu_FltVdcImplausible"}
    assert str(database().decode_message("VCU_STATUS", data)["Vcu_FltBmsStale"]) == "STALE"
    assert fault_word(unpack_vcu_status(data)) == word  # and back, as the campaign reads it


def test_each_vcu_fault_flag_sits_at_its_bit_of_the_fault_word():
    from firmware_model import config as c

    status = database().get_message_by_name("VCU_STATUS")
    bits = {s.name: s.start - 24 for s in status.signals if s.name.startswith("Vcu_Flt")}
    assert len(bits) == c.N_FAULT_FLAGS and sorted(bits.values()) == list(range(c.N_FAULT_FLAGS))
    named = {"Vcu_FltDriverStale": c.FLT_DRIVER_STALE, "Vcu_FltBmsStale": c.FLT_BMS_STALE,
             "Vcu_FltBmsLimitsStale": c.FLT_LIMITS_STALE, "Vcu_FltInvFlStale": c.FLT_INV_STALE0,
             "Vcu_FltCrcError": c.FLT_CRC, "Vcu_FltCounterError": c.FLT_COUNTER, "Vcu_FltOutOfRange": c.FLT_RANGE,
             "Vcu_FltSpeedImplausible": c.FLT_SPEED_PLAUSIBILITY, "Vcu_FltBatteryFault": c.FLT_BATTERY,
             "Vcu_FltInverterFault": c.FLT_INVERTER, "Vcu_FltBrakeOverride": c.FLT_BRAKE_OVERRIDE,
             "Vcu_FltVdcImplausible": c.FLT_VDC_PLAUSIBILITY}  # fmt: skip
    for name, mask in named.items():
        assert 1 << bits[name] == mask, name


def test_control_loop_messages_run_every_10ms():
    names = {m.name: m.cycle_time for m in database().messages}
    control = [n for n in names if n.startswith(("VCU_TRQ_CMD", "INV_", "DRIVER", "BMS_STATUS"))]
    assert len(control) == 10 and all(names[n] == 10 for n in control)


def test_enums_have_value_tables():
    db = database()
    assert db.get_message_by_name("VCU_STATUS").get_signal_by_name("Vcu_Mode").choices[2] == "SAFE"
    assert db.get_message_by_name("INV_RR_STATUS").get_signal_by_name("Inv_State").choices[3] == "FAULT"


def test_torque_commands_have_the_highest_priority():
    db = database()
    commands = [m.frame_id for m in db.messages if m.name.startswith("VCU_TRQ_CMD")]
    assert max(commands) < min(m.frame_id for m in db.messages if not m.name.startswith("VCU_TRQ_CMD"))


def test_xcp_ids_sit_between_the_vehicle_and_the_bench_clear_of_uds():
    cmd, res = transport_ids("XCP")
    vehicle = [m.frame_id for m in signal_messages() if not m.name.startswith("HIL_")]
    bench = [m.frame_id for m in signal_messages() if m.name.startswith("HIL_")]
    assert max(vehicle) < cmd < res < min(bench)  # a tool never delays a control frame; the clock never a tool
    assert not {cmd, res} & {0x7DF, 0x7E0, 0x7E8}  # UDS's usual functional, request and response IDs


def test_uds_ids_are_the_usual_functional_request_and_response_ones_below_the_bench():
    functional, request, response = transport_ids("ISOTP")
    assert (functional, request, response) == (0x7DF, 0x7E0, 0x7E8)  # ISO 15765-4's 11-bit IDs of the first ECU
    assert max(transport_ids("XCP")) < functional
    assert response < min(m.frame_id for m in signal_messages() if m.name.startswith("HIL_"))


TRANSPORT = ["XCP_CMD", "XCP_RES", "DIAG_FUNCTIONAL", "DIAG_REQUEST", "DIAG_RESPONSE"]


def test_transport_messages_are_left_out_of_the_signal_codecs():
    assert [m.name for m in database().messages if transport_protocol(m)] == TRANSPORT
    assert {m.name for m in signal_messages()} == {m.name for m in database().messages} - set(TRANSPORT)


@pytest.mark.parametrize(
    ("edit", "error"),
    [
        (('BA_ "TransportProtocol" BO_ 1760 "XCP";', 'BA_ "TransportProtocol" BO_ 1760 "CCP";'), "unknown Transport"),
        (("BO_ 1760 XCP_CMD: 8 TOOL", "BO_ 1760 XCP_CMD: 8 TOOL\n SG_ X : 0|8@1+ (1,0) [0|255] \"\" VCU"), "without"),
        (('BA_ "GenMsgSendType" BO_ 1760 1;', ""), "without signals"),
    ],
)
def test_a_transport_message_that_breaks_its_convention_is_refused(edit, error):
    text = dbc_text().replace(*edit)
    assert text != dbc_text()
    db = cantools.database.load_string(text, database_format="dbc", strict=True)
    with pytest.raises(conventions.ConventionError, match=error):
        conventions.check(db)


def test_worst_case_frame_lengths_match_the_literature():
    assert busload.worst_case_frame_bits(8) == 135
    assert busload.worst_case_frame_bits(0) == 55


def test_periodic_traffic_loads_the_bus_30_percent_or_less():
    assert 20.0 < busload.total_load_pct() <= 30.0


def test_generated_firmware_layout_is_up_to_date_with_the_dbc():
    committed = (ROOT / "firmware_model" / "wire_layout.py").read_text()
    assert committed == codegen.python_layout(database()), (
        "run: python -m dbc.codegen --python-layout firmware_model/wire_layout.py"
    )


def test_generated_firmware_codec_is_up_to_date_with_the_dbc():
    committed = (ROOT / "firmware_model" / "wire_codec.py").read_text()
    assert committed == codegen.python_codec(database()), (
        "run: python -m dbc.codegen --python-codec firmware_model/wire_codec.py"
    )


def test_a_dbc_that_breaks_the_crc_convention_is_refused():
    broken = (
        dbc_text()
        .replace("SG_ Drv_CRC : 0|8@1+", "SG_ Drv_CRC : 32|8@1+")
        .replace("SG_ Drv_BrakeDemand : 32|8@1+", "SG_ Drv_BrakeDemand : 0|8@1+")
    )
    db = cantools.database.load_string(broken, database_format="dbc", strict=False)
    with pytest.raises(conventions.ConventionError, match="CRC"):
        conventions.check(db)


@pytest.mark.parametrize(
    ("old", "new", "needle"),
    [
        ('BA_ "GenMsgCycleTime" BO_ 2032 0;', 'BA_ "GenMsgCycleTime" BO_ 2032 10;', "sent on an event, yet a"),
        ('BA_ "GenMsgCycleTime" BO_ 304 10;', 'BA_ "GenMsgCycleTime" BO_ 304 0;', "cyclic, but no GenMsgCycleTime"),
    ],
)
def test_a_cycle_time_that_contradicts_the_send_type_is_refused(old, new, needle):
    assert old in dbc_text()
    db = cantools.database.load_string(dbc_text().replace(old, new), database_format="dbc", strict=True)
    with pytest.raises(conventions.ConventionError, match=needle):
        conventions.check(db)
