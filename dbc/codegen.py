"""Generate, from the one DBC, the firmware's integer layouts and the ECU's C.

- `firmware_model/wire_layout.py`: message and signal layouts as integers
  (committed; a test fails when it is stale).
- `firmware_model/wire_codec.py`: per message, straight-line integer pack
  (with the E2E counter and CRC), CRC and unpack-with-range-check functions,
  the Python twin of cantools' C (committed; a test fails when it is stale).
- `shuttle_wire.h/.c`: cantools' C pack/unpack of raw signal structs, built
  without floating point (so cantools' float encode and its truncation,
  cantools issue 635, are not used: the firmware computes raw integers itself).
- `e2e_crc8_table.h`: the CRC-8 table of `firmware_model.e2e`, for `e2e_p01.c`.
- `shuttle_wire_glue.h/.c`: the message table (ID, E2E data ID, DLC), pack,
  unpack and DBC range check by frame ID over int64 arrays: what the ECU's
  receive and transmit paths (`firmware_model/c/ecu.c`) and the tests call.

Run: `shuttle-hil codegen --out DIR` (C), `python -m dbc.codegen --python-layout PATH --python-codec PATH`.
"""

from __future__ import annotations

import argparse
import hashlib
import math
import re
from fractions import Fraction
from importlib import resources
from pathlib import Path

import cantools
from cantools.database.can.c_source import camel_to_snake_case, generate

from dbc import conventions, database, dbc_text, fd, signal_messages
from firmware_model.e2e import CRC8_TABLE, after_data_id

C_DATABASE = "shuttle_wire"
C_STATIC_SOURCES = ("e2e_p01.c", "e2e_p01.h")  # hand-written, shipped in firmware_model/c


def dbc_hash() -> str:
    return hashlib.sha256(dbc_text().encode()).hexdigest()[:16]


def _banner() -> str:
    return f"GENERATED from dbc/shuttle.dbc (sha256 {dbc_hash()}) by dbc/codegen.py: do not edit."


def _raw_range(s: cantools.database.can.Signal) -> tuple[int, int, tuple[int, int]]:
    scale = Fraction(str(s.scale))
    offset = Fraction(str(s.offset))
    raw_min = math.ceil((Fraction(str(s.minimum)) - offset) / scale)
    raw_max = math.floor((Fraction(str(s.maximum)) - offset) / scale)
    lo, hi = (-(1 << (s.length - 1)), (1 << (s.length - 1)) - 1) if s.is_signed else (0, (1 << s.length) - 1)
    if not lo <= raw_min <= raw_max <= hi:
        raise conventions.ConventionError(f"{s.name}: range [{s.minimum}, {s.maximum}] does not fit {s.length} bits")
    return raw_min, raw_max, (scale.numerator, scale.denominator)


def python_layout(db: cantools.database.can.Database) -> str:
    conventions.check(db)
    lines = [
        f'"""{_banner()}"""',
        "",
        "from firmware_model.layout import MessageLayout, SignalLayout",
        "",
    ]
    names = []
    for m in sorted(signal_messages(db), key=lambda m: m.frame_id):
        names.append(m.name)
        lines.append(f"{m.name} = MessageLayout(")
        lines.append(
            f'    "{m.name}", 0x{m.frame_id:03X}, {m.length}, {m.cycle_time or 0}, '
            f'0x{m.dbc.attributes["E2EDataID"].value:04X}, "{m.senders[0]}",'
        )
        lines.append("    (")
        for s in m.signals:
            raw_min, raw_max, scale = _raw_range(s)
            lines.append(
                f'        SignalLayout("{s.name}", {s.start}, {s.length}, {s.is_signed}, {raw_min}, {raw_max}, '
                f'{scale}, "{s.unit or ""}"),'
            )
        lines.append("    ),")
        lines.append(f"    0x{secoc_data_id(m):04X},")
        lines.append(")")
    lines.append("")
    lines.append("# the senders of secured messages, each with its key")
    lines.append(f"SECOC_SENDERS = {secoc_senders(db)!r}")
    lines.append("MESSAGES: dict[int, MessageLayout] = {m.frame_id: m for m in (" + ", ".join(names) + ",)}")
    lines.append("BY_NAME: dict[str, MessageLayout] = {m.name: m for m in MESSAGES.values()}")
    return "\n".join(lines) + "\n"


def secoc_data_id(m: cantools.database.can.Message) -> int:
    """The message's SecOCDataID, 0 when it is not secured."""
    attrs = m.dbc.attributes if m.dbc else {}
    return attrs["SecOCDataID"].value if "SecOCDataID" in attrs else 0


def secoc_senders(db: cantools.database.can.Database) -> tuple[str, ...]:
    """The nodes that send secured messages, in the DBC's node order: the key file's names, the C's key index."""
    senders = {m.senders[0] for m in signal_messages(db) if secoc_data_id(m)}
    return tuple(n.name for n in db.nodes if n.name in senders)


def _crc_expr(data_id: int, dlc: int, byte: str) -> str:
    """E2E Profile 1 CRC over bytes 1..dlc-1, unrolled, from the register after the data ID."""
    expr = f"0x{after_data_id(data_id):02X}"
    for i in range(1, dlc):
        expr = f"_T[{expr} ^ {byte}[{i}]]"
    return expr


def _codec_functions(m: cantools.database.can.Message) -> list[str]:
    name = camel_to_snake_case(m.name)
    data_id = m.dbc.attributes["E2EDataID"].value
    _, counter, *payload = m.signals  # byte 0 is the CRC (dbc.conventions)
    args = ["counter", *(camel_to_snake_case(s.name) for s in payload)]
    terms = [f"(counter & 0x{(1 << counter.length) - 1:X}) << {counter.start}"]
    terms += [f"({a} & 0x{(1 << s.length) - 1:X}) << {s.start}" for a, s in zip(args[1:], payload, strict=True)]
    lines = [
        "",
        "",
        f"def pack_{name}({', '.join(f'{a}: int' for a in args)}) -> bytearray:",
        f'    """{m.name}: raw payload -> frame, alive counter and CRC filled."""',
        f'    b = ({" | ".join(terms)}).to_bytes({m.length}, "little")',
        "    frame = bytearray(b)",
        f"    frame[0] = {_crc_expr(data_id, m.length, 'b')}",
        "    return frame",
        "",
        "",
        f"def crc_{name}(d: bytes) -> int:",
        f'    """{m.name}: the CRC byte 0 must hold."""',
        f"    return {_crc_expr(data_id, m.length, 'd')}",
        "",
        "",
        f"def unpack_{name}(d: bytes) -> list[int] | None:",
        f'    """{m.name}: frame -> raw signals in DBC order; None if one is outside its DBC range."""',
        '    w = int.from_bytes(d, "little")',
    ]
    values = ["d[0]", f"w >> {counter.start} & 0x{(1 << counter.length) - 1:X}"]
    for a, s in zip(args[1:], payload, strict=True):
        raw_min, raw_max, _ = _raw_range(s)
        lines.append(f"    {a} = w >> {s.start} & 0x{(1 << s.length) - 1:X}")
        if s.is_signed:  # sign-extend by subtraction, as the C does (no shift of a negative value)
            lines.append(f"    if {a} >= 0x{1 << (s.length - 1):X}:")
            lines.append(f"        {a} -= 0x{1 << s.length:X}")
        lo, hi = (-(1 << (s.length - 1)), (1 << (s.length - 1)) - 1) if s.is_signed else (0, (1 << s.length) - 1)
        if raw_min != lo:
            lines.append(f"    if not {raw_min} <= {a} <= {raw_max}:")
        elif raw_max != hi:
            lines.append(f"    if {a} > {raw_max}:")
        if (raw_min, raw_max) != (lo, hi):
            lines.append("        return None")
        values.append(a)
    lines.append(f"    return [{', '.join(values)}]")
    return lines


def python_codec(db: cantools.database.can.Database) -> str:
    conventions.check(db)
    lines = [
        f'"""{_banner()}',
        "",
        "Straight-line integer pack and unpack per message, with C semantics: a raw value is",
        "masked to its length before it is shifted in; a signed one is sign-extended by",
        "subtracting 2^length. The CRC is E2E Profile 1's (`firmware_model.e2e`), unrolled.",
        '"""',
        "",
        "from firmware_model.e2e import CRC8_TABLE as _T",
        "from firmware_model.layout import Codec",
    ]
    registry = []
    for m in sorted(signal_messages(db), key=lambda m: m.frame_id):
        lines += _codec_functions(m)
        n = camel_to_snake_case(m.name)
        registry.append(f"    0x{m.frame_id:03X}: Codec(pack_{n}, crc_{n}, unpack_{n}),")
    lines += ["", "", "CODECS: dict[int, Codec] = {", *registry, "}"]
    return "\n".join(lines) + "\n"


def _struct_fields(header: str, message: str) -> list[tuple[str, str]]:
    """(C type, field) of a message struct, in declaration order, from cantools' header."""
    body = re.search(rf"struct {C_DATABASE}_{message}_t \{{(.*?)\n\}};", header, re.S)
    if body is None:
        raise RuntimeError(f"cantools header has no struct for {message}")
    return re.findall(r"^\s+(u?int\d+_t) (\w+);", body.group(1), re.M)


GLUE_HEADER = """/* GENERATED from dbc/shuttle.dbc by dbc/codegen.py: message table, pack/unpack by frame ID. */
#ifndef SHUTTLE_WIRE_GLUE_H
#define SHUTTLE_WIRE_GLUE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

typedef struct {{
    uint32_t frame_id;
    uint16_t data_id; /* E2EDataID */
    uint8_t dlc;
    uint8_t signals; /* CRC and counter included */
    uint16_t secoc_data_id; /* SecOCDataID; 0: not secured on the CAN FD bus */
    uint8_t sender; /* index in the secured senders (WIRE_SECOC_SENDERS: their keys); 0xFF: none */
    uint8_t reserved;
}} wire_message_t;

#define WIRE_MESSAGES ({messages}U)
#define WIRE_SECOC_SENDERS ({senders}U) /* {sender_names} */
#define WIRE_SECOC_SENDER_VCU ({vcu}U) /* the ECU's own key */
#define WIRE_MAX_SIGNALS ({max_signals}U)

extern const wire_message_t wire_messages[WIRE_MESSAGES]; /* by frame ID, ascending */

/* The index of a frame ID in wire_messages, or -1 when the DBC has no such message. */
int32_t wire_index(uint32_t frame_id);
/* Raw signals (DBC order) -> payload, and back; the cantools result (bytes, 0, or < 0 unknown/short). */
int wire_pack(uint32_t frame_id, const int64_t *raw, uint8_t *dst, size_t size);
int wire_unpack(uint32_t frame_id, const uint8_t *src, size_t size, int64_t *raw);
/* Every payload signal (after CRC and counter) inside its DBC range. */
bool wire_in_range(uint32_t frame_id, const int64_t *raw);

#endif /* SHUTTLE_WIRE_GLUE_H */
"""


def _glue_header(db: cantools.database.can.Database) -> str:
    messages = signal_messages(db)
    senders = secoc_senders(db)
    return GLUE_HEADER.format(
        messages=len(messages), max_signals=max(len(m.signals) for m in messages), senders=len(senders),
        sender_names=", ".join(senders), vcu=senders.index("VCU"),
    )  # fmt: skip


def _range_checks(m: cantools.database.can.Message) -> list[str]:
    """C conditions that hold when each payload signal of m is inside its DBC range (none: all values fit)."""
    conds = []
    for i, s in enumerate(m.signals[2:], start=2):
        raw_min, raw_max, _ = _raw_range(s)
        lo, hi = (-(1 << (s.length - 1)), (1 << (s.length - 1)) - 1) if s.is_signed else (0, (1 << s.length) - 1)
        if raw_min != lo:
            conds.append(f"(raw[{i}] >= {raw_min}LL)")
        if raw_max != hi:
            conds.append(f"(raw[{i}] <= {raw_max}LL)")
    return conds


def _glue(db: cantools.database.can.Database, header: str) -> str:
    messages = sorted(signal_messages(db), key=lambda m: m.frame_id)
    senders = secoc_senders(db)

    def sender(m: cantools.database.can.Message) -> int:
        return senders.index(m.senders[0]) if secoc_data_id(m) else 0xFF

    table = [
        f"    {{{m.frame_id}U, 0x{m.dbc.attributes['E2EDataID'].value:04X}U, {m.length}U, {len(m.signals)}U, "
        f"0x{secoc_data_id(m):04X}U, {sender(m)}U, 0U}},"
        for m in messages
    ]
    out = [
        f"/* GENERATED from dbc/shuttle.dbc (sha256 {dbc_hash()}): the message table, pack/unpack by frame ID. */",
        f'#include "{C_DATABASE}.h"',
        f'#include "{C_DATABASE}_glue.h"',
        "",
        "const wire_message_t wire_messages[WIRE_MESSAGES] = {",
        *table,
        "};",
        "",
        "int32_t wire_index(uint32_t frame_id)",
        "{",
        "    int32_t index = -1;",
        "    switch (frame_id) {",
        *(f"    case {m.frame_id}U: index = {i}; break;" for i, m in enumerate(messages)),
        "    default: break;",
        "    }",
        "    return index;",
        "}",
        "",
        "bool wire_in_range(uint32_t frame_id, const int64_t *raw)",
        "{",
        "    bool ok = true;",
        "    switch (frame_id) {",
    ]
    for m in messages:
        conds = _range_checks(m)
        if conds:
            out += [f"    case {m.frame_id}U:", f"        ok = {' && '.join(conds)};", "        break;"]
    out += ["    default:", "        break;", "    }", "    return ok;", "}", ""]
    out += [
        "int wire_pack(uint32_t frame_id, const int64_t *raw, uint8_t *dst, size_t size)",
        "{",
        "    int result = -1;",
        "    switch (frame_id) {",
    ]
    unpack = [
        "int wire_unpack(uint32_t frame_id, const uint8_t *src, size_t size, int64_t *raw)",
        "{",
        "    int result = -1;",
        "    switch (frame_id) {",
    ]
    for m in messages:
        name = camel_to_snake_case(m.name)
        fields = _struct_fields(header, name)
        out.append(f"    case {m.frame_id}U: {{")
        out.append(f"        struct {C_DATABASE}_{name}_t msg;")
        out += [f"        msg.{f} = ({t})raw[{i}];" for i, (t, f) in enumerate(fields)]
        out.append(f"        result = {C_DATABASE}_{name}_pack(dst, &msg, size);")
        out.append("        break;")
        out.append("    }")
        unpack.append(f"    case {m.frame_id}U: {{")
        unpack.append(f"        struct {C_DATABASE}_{name}_t msg;")
        unpack.append(f"        result = {C_DATABASE}_{name}_unpack(&msg, src, size);")
        unpack += [f"        raw[{i}] = (int64_t)msg.{f};" for i, (_, f) in enumerate(fields)]
        unpack.append("        break;")
        unpack.append("    }")
    tail = ["    default:", "        break;", "    }", "    return result;", "}", ""]
    return "\n".join(out + tail + unpack + tail)


def _crc_table_header() -> str:
    rows = [", ".join(f"0x{b:02X}U" for b in CRC8_TABLE[i : i + 12]) for i in range(0, 256, 12)]
    body = ", \\\n    ".join(rows)
    return (
        "/* GENERATED by dbc/codegen.py from firmware_model/e2e.py: CRC-8 SAE J1850, polynomial 0x1D. */\n"
        "#ifndef E2E_CRC8_TABLE_H\n#define E2E_CRC8_TABLE_H\n\n"
        f"/* the initialiser of e2e_p01.c's table (a macro: the table lives in the one function that reads it) */\n"
        f"#define E2E_CRC8_TABLE {{ \\\n    {body} \\\n}}\n\n#endif /* E2E_CRC8_TABLE_H */\n"
    )


def c_sources(db: cantools.database.can.Database | None = None) -> dict[str, str]:
    """File name -> text of every C file of the wire, generated and hand-written."""
    db = db or database()
    conventions.check(db)
    header, source, _, _ = generate(
        db, C_DATABASE, f"{C_DATABASE}.h", f"{C_DATABASE}.c", f"{C_DATABASE}_fuzzer.c", floating_point_numbers=False
    )
    files = {
        f"{C_DATABASE}.h": header,
        f"{C_DATABASE}.c": source,
        f"{C_DATABASE}_glue.h": _glue_header(db),
        f"{C_DATABASE}_glue.c": _glue(db, header),
        "e2e_crc8_table.h": _crc_table_header(),
    }
    c_dir = resources.files("firmware_model").joinpath("c")
    for name in C_STATIC_SOURCES:
        files[name] = c_dir.joinpath(name).read_text(encoding="utf-8")
    return files


def write_c(out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, text in c_sources().items():
        (out / name).write_text(text, encoding="utf-8")
        written.append(out / name)
    return written


def main() -> None:
    ap = argparse.ArgumentParser(description="generate the wire code from dbc/shuttle.dbc")
    ap.add_argument("--out", type=Path, help="directory for the C files")
    ap.add_argument("--python-layout", type=Path, help="path of firmware_model/wire_layout.py to rewrite")
    ap.add_argument("--python-codec", type=Path, help="path of firmware_model/wire_codec.py to rewrite")
    ap.add_argument("--fd-dbc", type=Path, help="path of dbc/shuttle_fd.dbc, the CAN FD variant, to rewrite")
    args = ap.parse_args()
    if args.out:
        for path in write_c(args.out):
            print(path)
    if args.python_layout:
        args.python_layout.write_text(python_layout(database()), encoding="utf-8")
        print(args.python_layout)
    if args.python_codec:
        args.python_codec.write_text(python_codec(database()), encoding="utf-8")
        print(args.python_codec)
    if args.fd_dbc:
        args.fd_dbc.write_text(fd.fd_text(dbc_text()), encoding="utf-8")
        print(args.fd_dbc)


if __name__ == "__main__":
    main()
