"""A bus log read back for `replay`: python-can's reader of its suffix, a damaged file one line, and the tail of a
log whose writer was killed read up to its last whole frame.

A run killed without its cleanup (SIGKILL, the machine's OOM killer) leaves its log as the writer last flushed it
(`hil.bench.buslog.FLUSH_EVERY_S`): a text log (.asc .csv .log .trc) may end in the middle of a line, a .gz one
in the middle of its deflate stream, a .blf one with its last object cut or its header's size not the file's. Such
a tail is cut off at the last whole frame and reported (`LogRead.torn`), not taken as a frame and not an error;
anything else a reader cannot parse is a damaged log.
"""

from __future__ import annotations

import gc
import io
import math
import re
import sys
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import NamedTuple

import can
from can.io.blf import BLFParseError
from can.io.player import MESSAGE_READERS

from firmware_model import secoc
from firmware_model.secoc_port import SECURED_IDS
from firmware_model.wire_layout import MESSAGES
from hil.bench import mf4_check
from hil.bench.buslog import COMPRESSED, log_suffix
from hil.bench.signals import interrupted

READ_FORMATS = tuple(sorted(MESSAGE_READERS))
TEXT_FORMATS = (".asc", ".csv", ".log", ".trc")  # a frame per line, each line ended by its writer
FIRST_FORMATS = (".asc", ".blf", ".csv", ".db", ".log", ".mf4", ".trc")  # python-can 4.6's, in a fixed order
# every suffix `read_log` reads, in an order that stays (a logs fuzz input's first byte indexes it): a reader a later
# python-can adds comes last
SUFFIXES = (*FIRST_FORMATS, *(s + COMPRESSED for s in TEXT_FORMATS),
            *sorted(set(READ_FORMATS) - set(FIRST_FORMATS)))  # fmt: skip
# what asammdf reads (and allocates, zero-filled) at once of a group's records: its default, 256 MiB, is allocated
# whole for a file that states that many (cg_cycle_count), whatever the file holds
MF4_FRAGMENT_BYTES = 4 << 20
BLF_OBJECT_HEADER_BYTES = 16  # an object's base header: "LOBJ", header size, header version, object size, type
CANDUMP_LINE = re.compile(r"\(\d+(\.\d+)?\)\s+\S+\s+[0-9A-Fa-f]{1,8}#(R\d?|[0-9A-Fa-f]*)(\s+[RT])?")


class ReplayError(ValueError):
    """The log cannot be read or holds no lockstep run."""


class LogRead(NamedTuple):
    frames: list[can.Message]
    torn: str | None  # how the log's tail was cut short (a killed writer), or None for a whole log


def read_log(path: Path) -> LogRead:
    """The frames of a bus log, by its suffix; a file that is not one is a one-line ReplayError."""
    if not path.exists():
        raise ReplayError(f"{path}: no such file")
    if not path.is_file():
        raise ReplayError(f"{path}: not a file")
    suffix = log_suffix(path)
    if suffix not in READ_FORMATS:
        formats = ", ".join(READ_FORMATS)
        raise ReplayError(f"{path}: the suffix must be one of {formats} (python-can's readers), optionally .gz")
    torn = None
    try:
        if suffix in TEXT_FORMATS:
            text, torn = _text(path)
            if suffix == ".log":
                _check_candump_lines(path, text)
            absolute = {"relative_timestamp": False} if suffix == ".asc" else {}  # the wall-clock stamps written
            frames = list(MESSAGE_READERS[suffix](io.StringIO(text), **absolute))
        elif suffix == ".blf":
            frames, torn = _blf(path)
        elif suffix == ".mf4":
            frames = _mf4(path)
        else:
            with can.LogReader(str(path)) as reader:
                frames = list(reader)
    except ReplayError:
        raise
    except Exception as exc:  # a third-party parser on untrusted bytes: anything it raises means a damaged file
        if interrupted(exc):
            raise  # but Ctrl-C or SIGTERM inside a C reader
        raise _unreadable(path, exc) from None
    if not frames:
        raise ReplayError(f"{path}: holds no frames in the format its suffix names ({suffix})")
    _check_frames(path, frames)
    return LogRead(frames, torn)


def _text(path: Path) -> tuple[str, str | None]:
    """A text log's lines up to its last whole one (gunzipped as far as its stream goes) and how it was torn."""
    data = path.read_bytes()
    torn = None
    if path.suffix.lower() == COMPRESSED:
        inflate = zlib.decompressobj(wbits=zlib.MAX_WBITS | 16)  # the gzip wrapper
        try:
            data = inflate.decompress(data)
        except zlib.error as exc:
            raise ReplayError(f"{path}: cannot read the log: a damaged gzip stream: {exc}") from None
        if not inflate.eof:
            torn = "its gzip stream ends unfinished"
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ReplayError(f"{path}: cannot read the log: not UTF-8 text at byte {exc.start}") from None
    if text and not text.endswith("\n"):
        cut = text.rfind("\n") + 1
        torn = f"its last line is cut ({len(text) - cut} bytes left out)" + (f"; {torn}" if torn else "")
        text = text[:cut]
    return text, torn


def _blf(path: Path) -> tuple[list[can.Message], str | None]:
    """A BLF's frames, and how it was torn: its last object cut (python-can's reader fails on it at the end of
    the file; anywhere else it is a damaged log), or its header's size not the file's (the writer's last flush
    was not its close)."""
    actual = path.stat().st_size
    reader = _SizedBlfReader(str(path))
    frames: list[can.Message] = []
    try:
        frames.extend(reader)
    except Exception as exc:
        if interrupted(exc) or isinstance(exc, BLFObjectError) or reader.file.tell() < actual:  # a damaged log
            raise
        return frames, "its last object is cut"
    finally:
        reader.stop()
    if reader.file_size != actual:
        return frames, f"its header states {reader.file_size} bytes, the file has {actual}"
    return frames, None


class BLFObjectError(BLFParseError):
    """An object no writer makes: a damaged log wherever it is (not a torn last object)."""


class _SizedBlfReader(can.BLFReader):
    """python-can's BLF reader, refusing an object smaller than an object's header: the reader steps from object
    to object by their sizes, and one of 0 bytes inside a container keeps it in one place for ever (python-can
    issues #1581, #1584); one of the file's own (a container's) of 15 bytes had it read the rest of the file as
    that object, and a log came back short without a word."""

    def __init__(self, file: str) -> None:
        super().__init__(file)
        start = pos = self.file.tell()  # the file's objects, each its size and padding to 4 bytes after the last
        while len(header := self.file.read(BLF_OBJECT_HEADER_BYTES)) == BLF_OBJECT_HEADER_BYTES:
            size = int.from_bytes(header[8:12], "little")
            if header[:4] != b"LOBJ":
                break  # python-can's own error, where it meets it
            if size < BLF_OBJECT_HEADER_BYTES:
                self.stop()
                raise BLFObjectError(f"an object of {size} bytes at byte {pos} (its header alone takes "
                                     f"{BLF_OBJECT_HEADER_BYTES})")  # fmt: skip
            pos += size + size % 4
            self.file.seek(pos)
        self.file.seek(start)

    def _parse_data(self, data: bytes) -> Iterator[can.Message]:
        pos = 0  # the objects of a container as the reader walks them: each at most 8 bytes (padding) after the last
        while (pos := data.find(b"LOBJ", pos, pos + 8)) >= 0 and pos + BLF_OBJECT_HEADER_BYTES <= len(data):
            size = int.from_bytes(data[pos + 8 : pos + 12], "little")  # signature, header size, version, then size
            if size < BLF_OBJECT_HEADER_BYTES:
                raise BLFObjectError(f"an object of {size} bytes (its header alone takes {BLF_OBJECT_HEADER_BYTES})")
            pos += size
        yield from super()._parse_data(data)


def _mf4(path: Path) -> list[can.Message]:
    """An MF4's frames. Given its name, asammdf reads an unfinalised file from a copy in the temporary folder,
    which a failed read left there: such a file is given as a file object (read from memory); a finalised one by
    its name (mapped). A failed read's half-made MDF4 raises in its `__del__` when it is collected (a traceback on
    stderr): that one is dropped. asammdf reads at most `MF4_FRAGMENT_BYTES` at once here."""
    import asammdf  # python-can's MF4 reader brings it in; a second or so to import

    previous = sys.unraisablehook
    fragment_bytes = asammdf.get_global_option("read_fragment_size")

    def drop_asammdfs(unraisable: sys.UnraisableHookArgs) -> None:
        if not getattr(unraisable.object, "__module__", "").startswith("asammdf."):
            previous(unraisable)

    sys.unraisablehook = drop_asammdfs
    asammdf.set_global_option("read_fragment_size", MF4_FRAGMENT_BYTES)  # an MDF takes it when it is made
    try:
        try:
            with path.open("rb") as file:
                unfinalised = _unfinalised(file)  # asammdf finalises it as it reads: in a copy of its own
                why = mf4_check.damaged(io.BytesIO(file.read()) if unfinalised else path)
                if why is not None:
                    raise ReplayError(f"{path}: a damaged log: {why}")
                file.seek(0)
                with can.MF4Reader(file if unfinalised else str(path)) as reader:
                    return list(reader)
        except ReplayError:
            raise
        except Exception as exc:  # left at the block's end, and with its frames the half-made MDF4
            if interrupted(exc):
                raise
            failed = _unreadable(path, exc)
        gc.collect()  # the half-made object, if a cycle kept it
    finally:
        sys.unraisablehook = previous
        asammdf.set_global_option("read_fragment_size", fragment_bytes)
    raise failed


def _unfinalised(file: io.BufferedReader) -> bool:
    """An MF4 whose identification block says it was not finalised (ASAM MDF 4.1: "UnFinMF ", or its standard
    flags set), which asammdf would read from a copy; the file left at its start."""
    block = file.read(64)
    file.seek(0)
    return block[:8] == b"UnFinMF " or block[60:62] not in (b"", b"\0\0")


def _unreadable(path: Path, exc: Exception) -> ReplayError:
    said = " ".join(str(exc).split())  # one line: a reader's message may hold the file's bytes (asammdf's does)
    said = re.sub(r"<_io\.BytesIO object at 0x[0-9a-f]+>", path.name, said)  # asammdf names the file object it read
    return ReplayError(f"{path}: cannot read the log: {type(exc).__name__}: {said}")


def _check_candump_lines(path: Path, text: str) -> None:
    for line_no, line in enumerate(text.splitlines(), start=1):
        if line.strip() and not CANDUMP_LINE.fullmatch(line.strip()):
            raise ReplayError(f"{path}:{line_no}: not a candump log line: '{line.strip()[:60]}'")


def _check_frames(path: Path, frames: list[can.Message]) -> None:
    """Every frame one a bus carries (a reader hands on what the file says: a .db row of NULLs, a stamp of NaN),
    and a DBC message's of the DBC's length."""
    lengths = {fid: layout.dlc for fid, layout in MESSAGES.items()}
    for i, msg in enumerate(frames, start=1):
        why = _not_a_frame(msg)
        if why is not None:
            raise ReplayError(f"{path}: a damaged log: frame {i} {why}")
        fd = msg.is_fd and msg.arbitration_id in SECURED_IDS  # the CAN FD bus's frame of it (`dbc.fd`)
        want = secoc.FRAME_BYTES if fd else lengths.get(msg.arbitration_id)
        if want is not None and not msg.is_extended_id and len(msg.data) != want:
            raise ReplayError(
                f"{path}: a damaged log: frame {i} (ID 0x{msg.arbitration_id:03X}) has {len(msg.data)} bytes, "
                f"the {'FD ' if fd else ''}DBC's is {want}"
            )


def _not_a_frame(msg: can.Message) -> str | None:
    """Why a frame read is not one a bus could have carried, or None."""
    t = msg.timestamp
    if isinstance(t, bool) or not isinstance(t, int | float) or not math.isfinite(t):
        return f"has no time stamp (it reads {t!r})"
    fid, bits = msg.arbitration_id, 29 if msg.is_extended_id else 11
    if isinstance(fid, bool) or not isinstance(fid, int) or not 0 <= fid < 1 << bits:
        return f"has no {bits}-bit identifier (it reads {fid!r})"
    if len(msg.data) > (64 if msg.is_fd else 8):
        kind = "CAN FD" if msg.is_fd else "classical"
        return f"(ID 0x{fid:03X}) has {len(msg.data)} data bytes, more than a {kind} frame carries"
    return None
