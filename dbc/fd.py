"""The CAN FD variant of a wire: the messages with a `SecOCDataID` as 20-byte CAN FD frames with bit-rate switching
(the DBC's `Baudrate` in arbitration, `BaudrateCANFD` in the data phase), carrying SecOC's fields after the
classical bytes (`firmware_model.secoc`); every other message stays a classical frame.

The classical DBC is the source; this derives the variant's DBC text from it (`dbc/shuttle_fd.dbc` is the
shuttle's, written by `python -m dbc.codegen --fd-dbc`, and a test keeps it fresh). The first eight bytes of a
secured frame are the classical message's, so the codecs, the generated C and E2E are the same on both buses.
"""

from __future__ import annotations

import functools
import re

import cantools

from dbc import scaling
from firmware_model import secoc

FD_DBC_NAME = "shuttle_fd.dbc"
FRAME_FORMATS = ('"StandardCAN","ExtendedCAN",' + '"reserved",' * 12 + '"StandardCAN_FD","ExtendedCAN_FD"')
STANDARD_CAN_FD = 14  # VFrameFormat's value for an FD frame with an 11-bit identifier (Vector's enumeration)

_BO = re.compile(r"^BO_ (\d+) (\w+): (\d+) (\w+)\n((?: SG_ .*\n)*)", re.MULTILINE)
_SECOC_ID = re.compile(r'^BA_ "SecOCDataID" BO_ (\d+) (\d+);$', re.MULTILINE)


def secured_ids(text: str) -> dict[int, int]:
    """Frame ID -> SecOC data ID of the messages a DBC text secures."""
    return {int(frame_id): int(data_id) for frame_id, data_id in _SECOC_ID.findall(text)}


def _secoc_signals(prefix: str, receivers: str) -> str:
    fv_bits, mac_bits = 8 * secoc.FRESHNESS_BYTES, 8 * secoc.MAC_BYTES
    return (
        f" SG_ {prefix}_Freshness : {8 * secoc.FRESHNESS_OFFSET}|{fv_bits}@1+ (1,0) [0|{(1 << fv_bits) - 1}] \"\" "
        f"{receivers}\n"
        f" SG_ {prefix}_Mac : {8 * secoc.MAC_OFFSET}|{mac_bits}@1+ (1,0) [0|{(1 << mac_bits) - 1}] \"\" {receivers}\n"
    )


def fd_text(text: str) -> str:
    """The FD variant of a classical DBC text."""
    secured = secured_ids(text)
    comments = []

    def frame(match: re.Match) -> str:
        frame_id, name, _length, sender, signals = match.groups()
        if int(frame_id) not in secured:
            return match.group(0)
        first = signals.splitlines()[0].split()
        prefix, receivers = first[1].rsplit("_", 1)[0], first[-1]
        comments.append(
            f'CM_ SG_ {frame_id} {prefix}_Freshness "SecOC: the low {8 * secoc.FRESHNESS_BYTES} bits of the '
            f'sender\'s 32-bit freshness value for this message (firmware_model/secoc.py).";\n'
            f'CM_ SG_ {frame_id} {prefix}_Mac "SecOC: the first {secoc.MAC_BYTES} bytes of AES-128-CMAC over the '
            f"SecOCDataID, bytes 0..7 and the full freshness value, in the CMAC's byte order (the value read "
            f'little-endian).";\n'
        )
        return f"BO_ {frame_id} {name}: {secoc.FRAME_BYTES} {sender}\n{signals}{_secoc_signals(prefix, receivers)}"

    text = _BO.sub(frame, text)
    note = (
        "CAN FD variant (dbc/fd.py): the messages with a SecOCDataID are CAN FD frames of "
        f"{secoc.FRAME_BYTES} bytes with bit-rate switching, data phase at BaudrateCANFD, their classical bytes "
        "followed by SecOC's freshness value and authenticator. "
    )
    text = text.replace('CM_ "', 'CM_ "' + note, 1).replace('BA_ "BusType" "CAN";', 'BA_ "BusType" "CAN FD";')
    text = text.replace("\nBA_DEF_ ", f"\n{''.join(comments)}BA_DEF_ ", 1)
    defs = f'BA_DEF_ BO_  "VFrameFormat" ENUM  {FRAME_FORMATS};\nBA_DEF_ BO_  "CANFD_BRS" ENUM  "0","1";\n'
    defaults = 'BA_DEF_DEF_  "VFrameFormat" "StandardCAN";\nBA_DEF_DEF_  "CANFD_BRS" "1";\n'
    values = "".join(f'BA_ "VFrameFormat" BO_ {i} {STANDARD_CAN_FD};\n' for i in sorted(secured))
    text = text.replace("\nBA_DEF_DEF_ ", f"\n{defs}BA_DEF_DEF_ ", 1)
    text = text.replace("\nBA_ ", f"\n{defaults}BA_ ", 1)
    return text.replace('\nBA_ "SecOCDataID"', f'\n{values}BA_ "SecOCDataID"', 1)


@functools.lru_cache(maxsize=8)
def database(scales: scaling.Scales = scaling.UNIT) -> cantools.database.can.Database:
    """The parsed FD variant of a vehicle's wire (strict)."""
    return cantools.database.load_string(fd_text(scaling.derived_text(scales)), database_format="dbc", strict=True)
