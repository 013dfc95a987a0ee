"""MF4 bus logs that state more than they hold (found by the logs fuzz harness): asammdf takes a file's sizes at
their word, so a file of kilobytes had `replay` hold gigabytes. Each is made here from a log python-can writes,
its fields set where ASAM MDF 4.1 puts them (every block: "##XX", 4 reserved bytes, its length and its link count
as UINT64, then its links, then its data), and `replay` must end in one line with its memory that of a whole log's."""

from __future__ import annotations

import struct
import subprocess
import sys
import zlib
from pathlib import Path

import can
import pytest

from hil.bench.log_read import read_log

HEADER = 24  # a block's id, reserved, length, link count
HD_AT = 64  # the HDBLOCK follows the 64-byte identification block; its first link is hd_dg_first
FRAMES = 20


def _written(path: Path, compression_level: int = 2) -> bytearray:
    with can.MF4Writer(str(path), compression_level=compression_level) as writer:
        for i in range(FRAMES):
            writer.on_message_received(can.Message(timestamp=1.0 + 0.01 * i, arbitration_id=0x100 + i % 3,
                                                   data=bytes(range(8)), channel=0))  # fmt: skip
    return bytearray(path.read_bytes())


def _link(data: bytearray, block: int, index: int) -> int:
    return struct.unpack_from("<Q", data, block + HEADER + 8 * index)[0]


def _fields(data: bytearray, block: int) -> int:
    """Where a block's data (after its links) starts."""
    return block + HEADER + 8 * struct.unpack_from("<Q", data, block + 16)[0]


def _first_group(data: bytearray) -> tuple[int, int]:
    """The first DGBLOCK (links dg_dg_next, dg_cg_first, dg_data, dg_md_comment) and its first CGBLOCK."""
    assert data[HD_AT : HD_AT + 4] == b"##HD"
    dg = _link(data, HD_AT, 0)
    assert data[dg : dg + 4] == b"##DG"
    cg = _link(data, dg, 1)
    assert data[cg : cg + 4] == b"##CG"
    return dg, cg


def _cycles(data: bytearray, cg: int, count: int) -> None:
    """CGBLOCK data: cg_record_id, cg_cycle_count (UINT64 each), cg_flags, cg_path_separator (UINT16 each), 4
    reserved bytes, cg_data_bytes, cg_inval_bytes (UINT32 each)."""
    struct.pack_into("<Q", data, _fields(data, cg) + 8, count)


def _pad(data: bytearray) -> None:
    data.extend(bytes(-len(data) % 8))  # blocks start on 8-byte boundaries


# Linux keeps a process's peak RSS across exec, and a forked child starts from its parent's RSS: `replay` is
# started by a small Python process, which reports its child's peak (kB) on its stdout, not this test's RSS
PEAK_OF_CHILD = """import os, signal, sys
pid = os.fork()
if pid == 0:
    signal.alarm(100)  # kept across exec: a hung replay ends (SIGALRM), and fails
    os.execv(sys.argv[1], sys.argv[1:])
_, status, usage = os.wait4(pid, 0)
print(usage.ru_maxrss)
sys.exit(os.waitstatus_to_exitcode(status))
"""


def _replayed(path: Path) -> tuple[int, str, int]:
    """`shuttle-hil replay PATH`: its exit code, its stderr and its own peak memory (kB)."""
    done = subprocess.run([sys.executable, "-c", PEAK_OF_CHILD, str(Path(sys.executable).with_name("shuttle-hil")),
                           "replay", str(path)], capture_output=True, text=True, timeout=150, check=False)  # fmt: skip
    return done.returncode, done.stderr, int(done.stdout.split()[-1])


@pytest.fixture(scope="module")
def whole_kb(tmp_path_factory) -> int:
    """What `replay` holds for a whole log python-can wrote (read whole, then exit 2: it is not a run's log)."""
    out = tmp_path_factory.mktemp("whole")
    _written(out / "bus.mf4")
    rc, err, kb = _replayed(out / "bus.mf4")
    assert rc == 2 and "has no VCU_STATUS" in err, err[-800:]
    assert kb < 600 << 10, f"{kb} kB: not replay's own peak"
    return kb


def _refused(path: Path, whole_kb: int, said: str) -> None:
    rc, err, kb = _replayed(path)
    assert rc == 2 and said in err, err[-800:]
    assert len(err.strip().splitlines()) == 1, err[-800:]
    assert kb < whole_kb + (64 << 10), f"replay held {kb >> 10} MB, a whole log's {whole_kb >> 10} MB"


def test_records_of_gigabytes_are_a_damaged_log(tmp_path, whole_kb):
    """A 9 kB file whose channel group stated 2.5 GB of invalidation bytes: asammdf allocated a buffer of one
    record before it read any, 2.7 GB, to end in an IndexError."""
    path = tmp_path / "bus.mf4"
    data = _written(path)
    _, cg = _first_group(data)
    record = _fields(data, cg) + 24  # cg_data_bytes, then cg_inval_bytes
    assert 0 < struct.unpack_from("<I", data, record)[0] < 100  # a frame's record
    struct.pack_into("<I", data, record + 4, 2_500_000_000)
    path.write_bytes(data)
    _refused(path, whole_kb, "states records of 2500000")


def test_a_cycle_count_of_billions_costs_no_more_than_a_whole_log(tmp_path, whole_kb):
    """A group stating 2^32 records of the 20 it holds: asammdf allocated its read buffer for them, 256 MiB at
    once (its default fragment), zero-filled. Read 4 MiB at a time now; the file stays damaged."""
    path = tmp_path / "bus.mf4"
    data = _written(path)
    _cycles(data, _first_group(data)[1], 1 << 32)
    path.write_bytes(data)
    _refused(path, whole_kb, "cannot read the log")


def test_a_data_list_naming_one_block_255_times_is_a_damaged_log(tmp_path, whole_kb):
    """An 11 kB file whose data list (DLBLOCK) links one DZBLOCK (1 MiB of zeros deflated to 1 kB) 255 times:
    255 MiB of records, 3 million frames, 0.9 GB held for 30 s. DZBLOCK data: dz_org_block_type "DT",
    dz_zip_type (0: deflate), a reserved byte, dz_zip_parameter (UINT32), dz_org_data_length, dz_data_length
    (UINT64); DLBLOCK: links dl_dl_next and dl_data[n], data dl_flags (bit 0: equal length), 3 reserved bytes,
    dl_count (UINT32), dl_equal_length (UINT64)."""
    path = tmp_path / "bus.mf4"
    data = _written(path)
    dg, cg = _first_group(data)
    _pad(data)
    inflated = 1 << 20
    deflated = zlib.compress(bytes(inflated), 9)
    dz_at = len(data)
    data += b"##DZ" + bytes(4) + struct.pack("<QQ", HEADER + 24 + len(deflated), 0)
    data += b"DT" + struct.pack("<BxIQQ", 0, 0, inflated, len(deflated)) + deflated
    _pad(data)
    dl_at, links = len(data), 255
    data += b"##DL" + bytes(4) + struct.pack("<QQ", HEADER + 8 * (1 + links) + 16, 1 + links)
    data += struct.pack(f"<{1 + links}Q", 0, *[dz_at] * links) + struct.pack("<B3xIQ", 1, links, inflated)
    struct.pack_into("<Q", data, dg + HEADER + 16, dl_at)  # dg_data
    _cycles(data, cg, 1 << 32)
    path.write_bytes(data)
    _refused(path, whole_kb, "(a block listed more than once)")


@pytest.mark.parametrize(("block", "through_junk"), [("DG", False), ("CG", False), ("CG", True), ("FH", False)])
def test_a_block_list_that_comes_back_to_its_block_is_a_damaged_log_not_a_reader_that_never_ends(
        tmp_path, whole_kb, block, through_junk):  # fmt: skip
    """A 6 kB file whose first data group named itself as the next (dg_dg_next, link 0): asammdf's count of the
    channel groups walked the list for ever (found by the logs fuzz harness). The same with a channel group's
    cg_cg_next, and with one naming 32 bytes that are no block whose "next" names it back: that count follows the
    DG and CG lists by their offsets alone; and with the file history's fh_fh_next (the HDBLOCK's link 1 names
    the first FHBLOCK)."""
    path = tmp_path / "bus.mf4"
    data = _written(path)
    at = {**dict(zip(("DG", "CG"), _first_group(data), strict=True)), "FH": _link(data, HD_AT, 1)}[block]
    assert data[at : at + 4] == f"##{block}".encode()
    if through_junk:
        _pad(data)
        junk = len(data)
        data += b"JUNK" + bytes(20) + struct.pack("<Q", at)  # where a block's link 0 would be: the CG's offset
        struct.pack_into("<Q", data, at + HEADER, junk)
    else:
        struct.pack_into("<Q", data, at + HEADER, at)
    path.write_bytes(data)
    _refused(path, whole_kb, f"its {block} blocks link back to the one at byte {at}")


@pytest.mark.parametrize("block", ["HD", "CN"])
def test_a_list_is_walked_by_its_fixed_links_whatever_link_count_its_block_states(tmp_path, whole_kb, block):
    """asammdf reads an HDBLOCK's and a CNBLOCK's links at their places, not by the link count the block states: a
    count of 0 kept a data group naming itself next (HD) or a channel naming itself next (cn_cn_next, the first
    CN of a CG: cg_cn_first, link 1) from the walk, and asammdf walked them for ever (found by a review)."""
    path = tmp_path / "bus.mf4"
    data = _written(path)
    dg, cg = _first_group(data)
    cn = _link(data, cg, 1)
    assert data[cn : cn + 4] == b"##CN"
    looped, counted = {"HD": (dg, HD_AT), "CN": (cn, cn)}[block]
    struct.pack_into("<Q", data, looped + HEADER, looped)
    struct.pack_into("<Q", data, counted + 16, 0)  # its link count
    path.write_bytes(data)
    _refused(path, whole_kb, f"blocks link back to the one at byte {looped}")


def test_an_unfinalised_log_whose_last_block_length_was_not_updated_is_read_whole(tmp_path):
    """ASAM MDF 4.1 id_unfin_flags bit 2: the last DTBLOCK's length not updated. asammdf mends it by writing to
    what it reads (python-can gives it a copy in memory); the check before it must too (a review found it handed
    the file itself: "UnsupportedOperation: write")."""
    path = tmp_path / "bus.mf4"
    data = _written(path, compression_level=0)  # DTBLOCKs
    assert b"##DT" in data
    data[0:8], data[60:62] = b"UnFinMF ", (1 << 2).to_bytes(2, "little")
    path.write_bytes(data)
    log = read_log(path)
    assert [m.arbitration_id for m in log.frames] == [0x100 + i % 3 for i in range(FRAMES)]


def test_an_unfinalised_log_asammdf_cannot_mend_is_a_damaged_log_not_a_reader_that_never_ends(tmp_path, whole_kb):
    """id_unfin_flags bit 2 (the last DTBLOCK's length not updated): asammdf looks for a data group's last DLBLOCK
    by reading the first again and again, for ever when the list has two (found by a review). DLBLOCK: links
    dl_dl_next and dl_data[n]; data dl_flags, 3 reserved bytes, dl_count (UINT32), then (dl_flags bit 0 clear)
    dl_offset[n] (UINT64)."""
    path = tmp_path / "bus.mf4"
    data = _written(path, compression_level=0)
    dg, _ = _first_group(data)
    dt = _link(data, dg, 2)
    assert data[dt : dt + 4] == b"##DT"
    _pad(data)
    second = len(data)
    data += b"##DL" + bytes(4) + struct.pack("<QQ", HEADER + 16 + 16, 2) + struct.pack("<QQ", 0, dt)
    data += struct.pack("<B3xIQ", 0, 1, 0)
    first = len(data)
    data += b"##DL" + bytes(4) + struct.pack("<QQ", HEADER + 16 + 16, 2) + struct.pack("<QQ", second, dt)
    data += struct.pack("<B3xIQ", 0, 1, 0)
    struct.pack_into("<Q", data, dg + HEADER + 16, first)  # dg_data
    data[0:8], data[60:62] = b"UnFinMF ", (1 << 2).to_bytes(2, "little")
    path.write_bytes(data)
    _refused(path, whole_kb, "asammdf cannot finalise it")
