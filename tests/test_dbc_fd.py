"""The CAN FD variant of the wire (dbc/fd.py, dbc/shuttle_fd.dbc): which messages it secures, their layout as
cantools reads it, and the rules on SecOCDataIDs."""

from __future__ import annotations

from pathlib import Path

import cantools
import pytest

from dbc import conventions, database, dbc_text, fd
from dbc.scaling import Scales
from firmware_model import secoc, wire_layout

ROOT = Path(__file__).resolve().parents[1]
SECURED = ("VCU_TRQ_CMD_FL", "VCU_TRQ_CMD_FR", "VCU_TRQ_CMD_RL", "VCU_TRQ_CMD_RR", "DRIVER_DEMAND", "BMS_STATUS",
           "BMS_LIMITS", "INV_FL_STATUS", "INV_FR_STATUS", "INV_RL_STATUS", "INV_RR_STATUS", "VCU_STATUS")  # fmt: skip


def test_the_committed_fd_dbc_is_derived_from_the_classical_one():
    committed = (ROOT / "dbc" / fd.FD_DBC_NAME).read_text(encoding="utf-8")
    assert committed == fd.fd_text(dbc_text()), "run: python -m dbc.codegen --fd-dbc dbc/shuttle_fd.dbc"


def test_the_safety_relevant_messages_are_secured_and_nothing_else():
    secured = {m.name for m in fd.database().messages if m.is_fd}
    assert secured == set(SECURED)
    assert {m.name for m in wire_layout.MESSAGES.values() if m.secoc_data_id} == set(SECURED)
    assert wire_layout.SECOC_SENDERS == ("VCU", "DRIVER", "BMS", "INV_FL", "INV_FR", "INV_RL", "INV_RR")


@pytest.mark.parametrize("name", SECURED)
def test_a_secured_message_keeps_its_classical_signals_and_adds_secocs(name):
    classical, variant = database().get_message_by_name(name), fd.database().get_message_by_name(name)
    assert (variant.length, variant.is_fd, classical.is_fd) == (20, True, False)
    assert variant.dbc.attributes["VFrameFormat"].value == fd.STANDARD_CAN_FD
    def layout(signals: list) -> list[tuple]:
        return [(s.name, s.start, s.length, s.is_signed, s.scale, s.offset) for s in signals]

    assert layout(variant.signals[: len(classical.signals)]) == layout(classical.signals)
    freshness, mac = variant.signals[len(classical.signals) :]
    assert (freshness.start, freshness.length, mac.start, mac.length) == (64, 16, 80, 64)
    assert freshness.name.endswith("_Freshness") and mac.name.endswith("_Mac")


def test_cantools_reads_a_secured_frame_the_sender_wrote():
    classical = database().get_message_by_name("DRIVER_DEMAND")
    variant = fd.database().get_message_by_name("DRIVER_DEMAND")
    values = {"Drv_CRC": 0, "Drv_Counter": 3, "Drv_Mode": 1, "Drv_Ready": 1, "Drv_TorqueDemand": -1234.5,
              "Drv_BrakeDemand": 12.5}  # fmt: skip
    sender = secoc.Sender(bytes(range(16)), variant.dbc.attributes["SecOCDataID"].value)
    sender.freshness = 0x12345
    frame = sender.protect(classical.encode(values))
    decoded = variant.decode(frame, decode_choices=False)
    assert {k: decoded[k] for k in values} == values
    assert decoded["Drv_Freshness"] == 0x2346
    assert decoded["Drv_Mac"] == int.from_bytes(frame[10:18], "little")


def test_the_fd_bus_has_its_two_bit_rates_and_a_vehicles_steps():
    db = fd.database(Scales(torque=2))
    assert db.dbc.attributes["BusType"].value == "CAN FD"
    assert (db.dbc.attributes["Baudrate"].value, db.dbc.attributes["BaudrateCANFD"].value) == (500_000, 2_000_000)
    assert db.get_message_by_name("VCU_TRQ_CMD_FL").get_signal_by_name("TrqCmd_Setpoint").scale == 0.02


@pytest.mark.parametrize(
    ("edit", "error"),
    [
        (('BA_ "SecOCDataID" BO_ 161 8353;', 'BA_ "SecOCDataID" BO_ 161 8352;'), "is VCU_TRQ_CMD_FL's too"),
        (('BA_ "SecOCDataID" BO_ 304 8496;', 'BA_ "SecOCDataID" BO_ 304 8496;\nBA_ "SecOCDataID" BO_ 1760 9000;'),
         "only cyclic messages of signals"),
        (('BA_ "SecOCDataID" BO_ 304 8496;', 'BA_ "SecOCDataID" BO_ 304 8496;\nBA_ "SecOCDataID" BO_ 2032 9000;'),
         "only cyclic messages of signals"),
    ],
)  # fmt: skip
def test_a_secoc_data_id_that_breaks_the_rules_is_refused(edit, error):
    text = dbc_text().replace(*edit)
    assert text != dbc_text()
    with pytest.raises(conventions.ConventionError, match=error):
        conventions.check(cantools.database.load_string(text, database_format="dbc", strict=True))
