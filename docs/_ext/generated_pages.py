"""Pages whose content is made from the sources at build time, so that they cannot drift from them.

A page holds a line `<!-- generated: NAME -->`; on reading (Sphinx's `source-read`), the line is replaced by the
Markdown of `GENERATORS[NAME]`: the DBC's messages and signals (`dbc/shuttle.dbc` through cantools), the exit
codes (`hil.cli.main.EXIT_MEANINGS`), the sweep's columns (`hil.batch.sweep.COLUMNS`), the vehicle file's
schema (`plant.vehicle_file.schema_markdown`, what `shuttle-hil vehicle schema` prints) and the ECU's A2L objects
(`hil.ecu.a2l.object_rows`: the calibration page, the measurements).
"""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import Any

MARKER = re.compile(r"^<!-- generated: ([a-z-]+) -->$", re.MULTILINE)


def _cell(text: object) -> str:
    """Text for a Markdown table cell: one line, pipes escaped."""
    return " ".join(str(text).split()).replace("|", "\\|")


def _table(header: tuple[str, ...], rows: list[tuple[object, ...]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def _number(x: float | None) -> str:
    return "" if x is None else f"{x:g}"


def dbc_markdown() -> str:
    """Every message of the DBC with its facts and comment, then its signals, each with its layout, scaling,
    range, unit, comment and value table."""
    import dbc

    db = dbc.database()
    out = [f"`dbc/{dbc.DBC_NAME}`: {dbc.BITRATE // 1000} kbit/s, {len(db.messages)} messages, "
           f"{sum(len(m.signals) for m in db.messages)} signals.", ""]
    out += [_table(("message", "ID", "DLC", "cycle", "E2E data ID", "sender", "receivers"), [
        (f"[`{m.name}`](#{m.name.lower()})", f"0x{m.frame_id:03X}", m.length,
         f"{m.cycle_time} ms" if m.cycle_time else "on event", _e2e_id(m), ", ".join(m.senders),
         ", ".join(sorted(m.receivers)))
        for m in db.messages
    ]), ""]
    for m in db.messages:
        out += [f"## {m.name}", "", f"ID 0x{m.frame_id:03X} ({m.frame_id}), {m.length} bytes, "
                + (f"every {m.cycle_time} ms" if m.cycle_time else "sent on event (no cycle time)")
                + f", E2E data ID {_e2e_id(m)}, from {', '.join(m.senders)} to {', '.join(sorted(m.receivers))}.",
                "", _cell(m.comment or ""), ""]
        if dbc.transport_protocol(m):
            protocol = dbc.transport_protocol(m)
            out += [f"No signals: its bytes are {protocol}'s packets ([XCP on CAN](../design/xcp.md)).", ""]
            continue
        rows = []
        for s in m.signals:
            values = "; ".join(f"{k} {v}" for k, v in (s.choices or {}).items())
            layout = f"{s.start}\\|{s.length} {'LE' if s.byte_order == 'little_endian' else 'BE'}"
            rows.append((f"`{s.name}`", layout, "signed" if s.is_signed else "unsigned", _number(s.scale),
                         _number(s.offset), f"{_number(s.minimum)} .. {_number(s.maximum)}", s.unit or "",
                         s.comment or "", values))
        out += [_table(("signal", "start\\|length", "type", "factor", "offset", "range", "unit", "comment",
                        "values"), rows), ""]
    return "\n".join(out)


def _e2e_id(message: Any) -> str:
    import dbc

    if dbc.transport_protocol(message):
        return f"none ({dbc.transport_protocol(message)})"
    attribute = message.dbc.attributes.get("E2EDataID")
    return f"0x{attribute.value:04X}" if attribute is not None else ""


def exit_codes_markdown() -> str:
    from hil.cli.main import EXIT_MEANINGS

    return _table(("code", "meaning"), [(code, meaning) for code, meaning in EXIT_MEANINGS.items()])


def sweep_columns_markdown() -> str:
    from hil.batch.sweep import COLUMNS

    return _table(("column", "meaning"), [(f"`{name}`", meaning) for name, meaning in COLUMNS.items()])


def vehicle_schema_markdown() -> str:
    import plant.params  # noqa: F401 (before plant.vehicle_file, as the command imports them)
    from plant import vehicle_file

    return vehicle_file.schema_markdown()


def _a2l_rows() -> tuple[list, list]:
    import plant.params  # noqa: F401 (before the calibration, as every script does)
    from firmware_model.calibration import CALIBRATION
    from hil.ecu.a2l import object_rows

    return object_rows(CALIBRATION)


def xcp_calibration_markdown() -> str:
    """The calibration page's parameters as the shuttle's A2L gives them."""
    rows, _ = _a2l_rows()
    return _table(("parameter", "A2L object", "address", "type", "elements", "unit", "limits", "meaning"),
                  [(f"`{r[0]}`", *r[1:]) for r in rows])


def xcp_measurements_markdown() -> str:
    """The measurement area's variables as the A2L gives them."""
    _, rows = _a2l_rows()
    return _table(("measurement", "address", "type", "unit", "meaning"), [(f"`{r[0]}`", *r[1:]) for r in rows])


def diag_dtcs_markdown() -> str:
    """The ECU's DTCs (firmware_model/diag.py), with their monitors and debounce."""
    from firmware_model import config, diag

    flags = {getattr(config, n): n for n in dir(config) if n.startswith("FLT_")}
    flags |= {config.FLT_INV_STALE0 << w: f"FLT_INV_STALE{w}" for w in range(4)}
    return _table(("DTC", "3 bytes", "fault word bit (monitor)", "debounce up / down", "meaning"),
                  [(f"`{d.name}`", f"0x{d.number:06X}", f"{d.flag.bit_length() - 1} `{flags[d.flag]}`",
                    f"{d.up} / {d.down}", d.text) for d in diag.DTCS])  # fmt: skip


def diag_dids_markdown() -> str:
    """The ECU's data identifiers as the shuttle's description gives them."""
    import plant.params  # noqa: F401 (before the calibration, as every script does)
    from firmware_model.calibration import CALIBRATION
    from hil.ecu.diag_description import description

    rows = []
    for d in description(CALIBRATION)["dids"]:
        how = "read, write" if d["writable"] else "read"
        value = f"{d['count']} x {d['type']}" if d["type"] != "ascii" else f"ascii, {d['bytes']} bytes"
        scale = "-" if d["type"] == "ascii" else f"{_number(d['scale'])} {d['unit']}".strip()
        rows.append((f"0x{d['did']:04X}", f"`{d['name']}`", value, scale, "yes" if d["snapshot"] else "", how,
                     d["text"]))  # fmt: skip
    return _table(("DID", "name", "value", "scale (shuttle)", "snapshot", "access", "meaning"), rows)


GENERATORS: dict[str, Callable[[], str]] = {
    "diag-dtcs": diag_dtcs_markdown,
    "diag-dids": diag_dids_markdown,
    "dbc": dbc_markdown,
    "xcp-calibration": xcp_calibration_markdown,
    "xcp-measurements": xcp_measurements_markdown,
    "exit-codes": exit_codes_markdown,
    "sweep-columns": sweep_columns_markdown,
    "vehicle-schema": vehicle_schema_markdown,
}


def _fill(app: Any, docname: str, source: list[str]) -> None:
    def generated(match: re.Match[str]) -> str:
        name = match.group(1)
        if name not in GENERATORS:
            raise ValueError(f"{docname}: no generator named {name!r} (docs/_ext/generated_pages.py)")
        return GENERATORS[name]()

    source[0] = MARKER.sub(generated, source[0])


def setup(app: Any) -> dict[str, Any]:
    app.connect("source-read", _fill)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
