"""The ECU's diagnostic description, a file a tester loads (JSON): its addressing, timing and security, every DTC
and data identifier with its codec (scale and unit from the vehicle's wire), the snapshot and extended data
records; generated from `firmware_model.diag`, as the server's C tables are. `load` reads one back, checked."""

from __future__ import annotations

import json
from fractions import Fraction
from pathlib import Path
from typing import Any

from dbc import transport_ids
from dbc.scaling import Scales, database
from firmware_model import diag
from firmware_model.calib import Calibration
from plant.user_files import RefusedFileError, read_regular

FORMAT = "shuttle-hil diagnostic description 1"
MAX_BYTES = 16 << 20  # a description is some 10 kB: beyond this it is not one
KEY_ALGORITHM = ("seed_key_v1: k = seed xor secret; twice k = (k xor k >> 16) * 0x045D9F3B mod 2^32; "
                 "key = k xor k >> 16; seed and key big-endian")  # fmt: skip


class DescriptionError(ValueError):
    """A description file this tester cannot use (one line: what is wrong)."""


def _signal_scale(name: str, scales: Scales) -> tuple[float, str]:
    db = database(scales)
    signal = next(s for m in db.messages for s in m.signals if s.name == name)
    return float(signal.scale), signal.unit or ""


def _did(d: diag.Did, ids: dict[int, str], scales: Scales) -> dict[str, Any]:
    scale, unit = _signal_scale(d.signal, scales) if d.signal else (float(Fraction(*d.scale)), d.unit)
    row = {"did": d.number, "name": d.name, "type": d.kind, "count": d.count, "bytes": d.size, "scale": scale,
           "unit": unit, "signal": d.signal, "snapshot": d.snapshot, "writable": d.writable,
           "text": d.text}  # fmt: skip
    if d.kind == "ascii":
        row["value"] = ids[d.number].rstrip()
    return row


def description(cal: Calibration) -> dict[str, Any]:
    functional, request, response = transport_ids("ISOTP")
    ids = diag.identification(cal)
    scales = Scales(*cal.wire_steps)
    return {
        "format": FORMAT,
        "ecu": {"vehicle": diag.vehicle_name(cal), "calibration_id": cal.source_hash},
        "addressing": {"functional_id": functional, "request_id": request, "response_id": response,
                       "padding": diag.ISOTP_PADDING, "block_size": 0, "st_min": 0},
        "timing": {"p2_server_ms": diag.P2_SERVER_MS, "p2_star_server_ms": diag.P2_STAR_SERVER_MS,
                   "s3_server_ms": diag.S3_SERVER_TICKS * 10},
        "security": {"level": 1, "seed_bytes": 4, "key_bytes": 4, "algorithm": KEY_ALGORITHM,
                     "secret": f"0x{diag.SECURITY_SECRET:08X}", "attempts": diag.SECURITY_ATTEMPTS,
                     "delay_ms": diag.SECURITY_DELAY_TICKS * 10},
        "dtc_status_availability_mask": diag.STATUS_AVAILABILITY_MASK,
        "dtcs": [{"dtc": d.number, "code": d.name, "fault_bit": d.flag.bit_length() - 1, "text": d.text,
                  "debounce": {"up": d.up, "down": d.down}} for d in diag.DTCS],
        "dids": [_did(d, ids, scales) for d in diag.DIDS],
        "snapshot": {"record": diag.SNAPSHOT_RECORD, "dids": [d.number for d in diag.SNAPSHOT_DIDS]},
        "extended_data": [{"record": diag.EXTENDED_OCCURRENCE, "name": "occurrence_counter", "bytes": 1},
                          {"record": diag.EXTENDED_AGING, "name": "aging_counter", "bytes": 1}],
    }  # fmt: skip


def write(cal: Calibration, path: Path) -> None:
    path.write_text(json.dumps(description(cal), indent=1) + "\n")


def load(path: Path) -> dict[str, Any]:
    """A description file, checked for what a tester needs (DescriptionError otherwise)."""
    try:
        doc = json.loads(read_regular(path, MAX_BYTES, "a description"))
    except RefusedFileError as exc:
        raise DescriptionError(f"{path}: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise DescriptionError(f"{path}: cannot be read ({exc.__class__.__name__})") from None
    except json.JSONDecodeError as exc:
        raise DescriptionError(f"{path}: not JSON (line {exc.lineno}: {exc.msg})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise DescriptionError(f"{path}: not a {FORMAT!r} file")
    try:
        for did in doc["dids"]:
            if did["type"] not in ("ascii", "i32", "u8") or not 0 <= int(did["did"]) <= 0xFFFF:
                raise DescriptionError(f"{path}: data identifier {did.get('did')!r} of unknown type or number")
        for key in ("functional_id", "request_id", "response_id"):
            if not 0 <= int(doc["addressing"][key]) <= 0x7FF:
                raise DescriptionError(f"{path}: addressing {key} is not an 11-bit identifier")
        int(doc["security"]["secret"], 16)
        [int(d["dtc"]) for d in doc["dtcs"]]
    except (KeyError, TypeError, ValueError) as exc:
        if isinstance(exc, DescriptionError):
            raise
        raise DescriptionError(f"{path}: incomplete or malformed ({exc.__class__.__name__}: {exc})") from None
    return doc
