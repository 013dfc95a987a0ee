"""What an MF4 bus log states that no writer makes and asammdf (python-can's MF4 reader) takes at its word,
checked before its frames are read; each found by the logs fuzz harness or built after it by a review.

ASAM MDF 4.1 blocks: "##XX", 4 reserved bytes, the block's length and its link count (UINT64 each), its links
(UINT64 file offsets, 0 for none), then its data. A file of kilobytes that states gigabytes had `replay` hold them,
and one whose block list comes back to itself had it walk for ever.
"""

from __future__ import annotations

import io
import mmap
import struct
from pathlib import Path

# an MF4 channel group's record: python-can's CAN_DataFrame one is 84 bytes (64 data bytes inline), an Ethernet
# frame's ~1.5 kB: a bound with room for any bus log's
RECORD_MAX_BYTES = 1 << 20
HEADER_BYTES = 24
HD_AT = 64  # the HDBLOCK follows the 64-byte identification block
# the lists asammdf walks to their end: a block's (link index, the block it names) of ASAM MDF 4.1's links. HD:
# hd_dg_first, hd_fh_first, hd_ch_first, hd_at_first, hd_ev_first; DG: dg_dg_next, dg_cg_first, dg_data; CG:
# cg_cg_next, cg_cn_first, cg_sr_first; CN: cn_cn_next, cn_composition, cn_data; CA: ca_composition; the next
# of FH, CH (and ch_ch_first), AT, EV, SR, DL; HL: hl_dl_first
DATA = (b"##DL", b"##HL")
LISTS = {b"##HD": ((0, b"##DG"), (1, b"##FH"), (2, b"##CH"), (3, b"##AT"), (4, b"##EV")),
         b"##DG": ((0, b"##DG"), (1, b"##CG"), *((2, k) for k in DATA)),
         b"##CG": ((0, b"##CG"), (1, b"##CN"), (4, b"##SR")),
         b"##CN": ((0, b"##CN"), (1, b"##CN"), (1, b"##CA"), *((5, k) for k in DATA)),
         b"##CA": ((0, b"##CN"), (0, b"##CA")), b"##CH": ((0, b"##CH"), (1, b"##CH")),
         **{k: ((0, k),) for k in (b"##FH", b"##AT", b"##EV", b"##SR", b"##DL")}, b"##HL": ((0, b"##DL"),)}  # fmt: skip
# id_unfin_flags (UINT16 at byte 60) asammdf mends by finding a data group's last DLBLOCK: the last DTBLOCK's
# length, the last DLBLOCK. Its _finalize (asammdf 8.8) reads the list's first DLBLOCK again and again for it
LAST_DL_MENDED = 0x04 | 0x10
BY_OFFSET = (b"##DG", b"##CG")  # the lists asammdf counts by their links' offsets, not checking the blocks' ids


def damaged(source: io.BytesIO | Path) -> str | None:
    """Why the MF4 (a copy in memory, or a file, mapped) is a damaged log, or None: a block list that comes back
    to a block, records larger than any bus log's, data blocks holding more bytes than the file."""
    if isinstance(source, io.BytesIO):
        with source.getbuffer() as data:  # released before asammdf reads: it may write (finalise) the copy
            why, file_bytes = _loop(data) or _unmendable(data), len(data)
    else:
        with source.open("rb") as file, mmap.mmap(file.fileno(), 0, access=mmap.ACCESS_READ) as data:
            why, file_bytes = _loop(data), len(data)
    return why or _oversized(source if isinstance(source, io.BytesIO) else str(source), file_bytes)


def _u64(data: memoryview | mmap.mmap, at: int) -> int:
    return struct.unpack_from("<Q", data, at)[0] if at + 8 <= len(data) else 0  # past the end: asammdf says so


def _loop(data: memoryview | mmap.mmap) -> str | None:
    """A list of LISTS that names a block twice: each of their blocks is in one list once, and asammdf's walk of
    one that comes back never ends. Its count of the channel groups (count_channel_groups)
    follows the DG and CG lists' links by their offsets alone, whatever block is there: so does this."""
    seen: set[tuple[int, bytes]] = set()
    todo = [(HD_AT, b"##HD")]  # (a block's offset, the list it is in)
    while todo:
        at, kind = todo.pop()
        if at == 0 or at + HEADER_BYTES > len(data):
            continue  # the list's end, or past the file's: asammdf says so itself
        if kind not in BY_OFFSET and bytes(data[at : at + 4]) != kind:
            continue  # not the list's block: asammdf's reader of it refuses it
        if (at, kind) in seen:
            return f"its {kind[2:].decode()} blocks link back to the one at byte {at}"
        seen.add((at, kind))
        # each link at its place in the block's fixed links, whatever link count the block states: asammdf's
        # readers of HD, FH and CN blocks take them so
        todo.extend((_u64(data, at + HEADER_BYTES + 8 * i), k) for i, k in LISTS[kind])
    return None


def _unmendable(data: memoryview) -> str | None:
    """An unfinalised file asammdf would mend by walking to a data list's last DLBLOCK, whose list has two: its
    walk never ends. Only a copy is finalised (an unfinalised file), and its lists do not come back (`_loop`)."""
    if len(data) < 62 or not struct.unpack_from("<H", data, 60)[0] & LAST_DL_MENDED:
        return None
    dg = _u64(data, HD_AT + HEADER_BYTES)
    while dg and dg + HEADER_BYTES <= len(data):
        listed = _u64(data, dg + HEADER_BYTES + 16)  # dg_data
        if bytes(data[listed : listed + 4]) == b"##HL":
            listed = _u64(data, listed + HEADER_BYTES)  # hl_dl_first
        if bytes(data[listed : listed + 4]) == b"##DL" and _u64(data, listed + HEADER_BYTES):
            return (f"unfinalised, and its data list at byte {listed} has more than one DLBLOCK: asammdf cannot "
                    "finalise it (its finalisation reads the list's first block for ever)")  # fmt: skip
        dg = _u64(data, dg + HEADER_BYTES)  # dg_dg_next
    return None


def _oversized(source: io.BytesIO | str, file_bytes: int) -> str | None:
    """Records larger than any bus log's: asammdf allocates a buffer of at least one record (CGBLOCK cg_data_bytes
    + cg_inval_bytes, two UINT32) before it reads any: a 9 kB file stating 2.5 GB of invalidation bytes took
    2.7 GB (a VLSD group's two fields are one UINT64, the size of its variable-length data: cg_flags bit 0, not
    checked). Data blocks holding more bytes than the file: a DLBLOCK naming one DZBLOCK 255 times, an 11 kB file,
    made 3 million frames and 0.9 GB. The blocks are read by asammdf, its bus frames not (process_bus_logging)."""
    import asammdf  # python-can's MF4 reader brings it in; a second or so to import
    from asammdf.blocks.v4_constants import FLAG_CG_VLSD

    with asammdf.MDF(source, process_bus_logging=False) as mdf:  # a file object is left open
        stored = 0
        for number, group in enumerate(mdf.groups, start=1):
            record_bytes = group.channel_group.samples_byte_nr + group.channel_group.invalidation_bytes_nr
            if not group.channel_group.flags & FLAG_CG_VLSD and record_bytes > RECORD_MAX_BYTES:
                return f"channel group {number} states records of {record_bytes} bytes (at most {RECORD_MAX_BYTES})"
            stored += sum(block.compressed_size or 0 for block in group.get_data_blocks())
    if stored > file_bytes:
        return f"its data blocks hold {stored} bytes, the file has {file_bytes} (a block listed more than once)"
    return None
