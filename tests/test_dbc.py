"""The DBC: loads cleanly, follows the project's conventions, fits the bus."""

from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path

import cantools
import pytest

from dbc import busload, codegen, conventions, database, dbc_text

ROOT = Path(__file__).resolve().parents[1]


def test_dbc_loads_strictly_without_a_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        db = cantools.database.load_string(dbc_text(), database_format="dbc", strict=True)
    assert len(db.messages) == 14  # 12 of the vehicle, 2 of the lockstep clock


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
    assert m.cycle_time in (10, 100)
    assert m.senders and all(s.receivers for s in m.signals)
    assert m.comment
    for s in m.signals[2:]:
        if s.scale != 1 and s.choices is None:
            assert s.unit, f"{s.name} has a scale but no unit"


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
