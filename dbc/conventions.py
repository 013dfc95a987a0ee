"""What every message of the DBC must satisfy, checked before code is generated."""

from __future__ import annotations

import cantools

from dbc import transport_protocol

CRC_SIGNAL = (0, 8)  # start bit, length
COUNTER_SIGNAL = (8, 4)


class ConventionError(ValueError):
    """The DBC breaks a rule that the codecs rely on."""


TRANSPORT_PROTOCOLS = ("XCP", "ISOTP")


def _check_transport(m: cantools.database.can.Message, where: str) -> None:
    """A transport message: its protocol's bytes (up to 8), on its protocol's events, no signals, no E2E."""
    protocol = transport_protocol(m)
    if protocol not in TRANSPORT_PROTOCOLS:
        known = ", ".join(TRANSPORT_PROTOCOLS)
        raise ConventionError(f"{where}: unknown TransportProtocol {protocol!r} (known: {known})")
    if m.length != 8 or m.signals or m.send_type != "OnEvent":
        raise ConventionError(f"{where}: a transport message is 8 bytes on event, without signals")


def _check_secoc(db: cantools.database.can.Database) -> None:
    """SecOCDataIDs: unique, on cyclic messages of signals only (a transport or the bench's clock is not secured)."""
    seen: dict[int, str] = {}
    for m in db.messages:
        attrs = m.dbc.attributes if m.dbc else {}
        if "SecOCDataID" not in attrs or not attrs["SecOCDataID"].value:
            continue
        data_id, where = attrs["SecOCDataID"].value, f"{m.name} (0x{m.frame_id:03X})"
        if transport_protocol(m) or m.send_type == "OnEvent":
            raise ConventionError(f"{where}: only cyclic messages of signals are secured (SecOCDataID)")
        if data_id in seen:
            raise ConventionError(f"{where}: SecOCDataID 0x{data_id:04X} is {seen[data_id]}'s too")
        seen[data_id] = m.name


def check(db: cantools.database.can.Database) -> None:
    _check_secoc(db)
    data_ids = set()
    for m in db.messages:
        where = f"{m.name} (0x{m.frame_id:03X})"
        if m.is_extended_frame or m.frame_id > 0x7FF:
            raise ConventionError(f"{where}: only 11-bit identifiers are used")
        if not 1 <= m.length <= 8:
            raise ConventionError(f"{where}: classical CAN frames carry 1..8 bytes")
        if transport_protocol(m):
            _check_transport(m, where)
            continue
        if m.send_type == "OnEvent" and m.cycle_time is not None:
            raise ConventionError(f"{where}: sent on an event, yet a GenMsgCycleTime of {m.cycle_time} ms")
        if m.send_type != "OnEvent" and not m.cycle_time:
            raise ConventionError(f"{where}: cyclic, but no GenMsgCycleTime")
        attrs = m.dbc.attributes if m.dbc else {}
        if "E2EDataID" not in attrs:
            raise ConventionError(f"{where}: no E2EDataID")
        data_id = attrs["E2EDataID"].value
        if data_id in data_ids:
            raise ConventionError(f"{where}: E2EDataID 0x{data_id:04X} is used twice")
        data_ids.add(data_id)
        if len(m.signals) < 2:
            raise ConventionError(f"{where}: needs a CRC and a counter signal")
        crc, counter = m.signals[0], m.signals[1]
        if (crc.start, crc.length, crc.is_signed) != (*CRC_SIGNAL, False) or not crc.name.endswith("_CRC"):
            raise ConventionError(f"{where}: the first signal must be the CRC at bits 0..7")
        if (counter.start, counter.length) != COUNTER_SIGNAL or not counter.name.endswith("_Counter"):
            raise ConventionError(f"{where}: the second signal must be the counter at bits 8..11")
        for s in m.signals:
            if s.byte_order != "little_endian":
                raise ConventionError(f"{where}.{s.name}: only Intel (little-endian) signals are supported")
            if s.is_float or s.length > 32:
                raise ConventionError(f"{where}.{s.name}: integer signals of at most 32 bits only")
            if s.minimum is None or s.maximum is None:
                raise ConventionError(f"{where}.{s.name}: needs a physical range")
