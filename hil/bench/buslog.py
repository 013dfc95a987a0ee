"""A bus log in any format python-can writes, chosen by its suffix (`can.Logger`: .asc, .blf, .csv, .db,
.log candump, .mf4, .trc, .txt; a further .gz compresses).

Time stamps are wall-clock times: the run's start (or `SOURCE_DATE_EPOCH`, when set, for logs that are the
same from run to run) plus the bench's time of each frame: simulated time under the lockstep clock,
monotonic time since the start in real time.  The ASC header says which.  `close` is called however the
run ends, so an interrupted run keeps its log up to that point.

Flush policy: the log is handed to the operating system every `FLUSH_EVERY_S` of wall-clock time, after a whole
frame (a text log's buffer, a .gz stream's deflate state by a sync flush, a .blf's container of the frames so
far and its header), so that a run killed without its cleanup (SIGKILL, the OOM killer) loses at most that much
of its log; `hil.bench.log_read` reads such a log up to its last whole frame.  Two formats cannot be flushed
so: .mf4 (asammdf writes the whole file when it is closed: a killed run leaves it empty) and .db (python-can's
writer thread commits at most every 5 s or 500 frames, and lags behind a fast lockstep run).
"""

from __future__ import annotations

import copy
import gzip
import os
import time
from collections.abc import Mapping, Sequence
from datetime import datetime
from pathlib import Path
from typing import Any, Protocol

import can
from can.io.logger import MESSAGE_WRITERS

FORMATS = tuple(sorted(MESSAGE_WRITERS))
FD_FORMATS = (".asc", ".blf", ".log", ".mf4", ".txt")  # python-can writes (and but .txt reads) FD and BRS in these
COMPRESSED = ".gz"
UNCOMPRESSIBLE = (".blf", ".db", ".mf4")  # python-can refuses .blf.gz and .db.gz; an MDF writer seeks back
LAST_EPOCH_S = 253_402_300_799  # 9999-12-31 23:59:59 UTC: the last time a log's date (and the OS) can hold
SQLITE_DRAIN_S = 120.0  # the most a .db log's close waits for its writer thread
FLUSH_EVERY_S = 0.1  # wall clock between two flushes of the log to the operating system
INVERT = "invert"  # a filter that matches when the masked identifiers differ (python-can's ID~MASK)
_CLOCK_NOTE = {
    "lockstep": "lockstep clock: time stamps are simulated time from the run's wall-clock start",
    "realtime": "realtime clock: time stamps are wall-clock time",
}


class FrameSink(Protocol):
    """Where a node's frames go besides the bus: a `BusLog`, or anything with its two methods."""

    def write(self, msg: can.Message, t_s: float, is_rx: bool) -> None: ...

    def close(self) -> None: ...


class LogError(ValueError):
    """The log file cannot be written (suffix, a missing library, or the file system)."""


def log_suffix(path: Path) -> str:
    """The format's suffix (before a .gz), lower case."""
    suffixes = [s.lower() for s in path.suffixes]
    return suffixes[-2] if suffixes[-1:] == [COMPRESSED] and len(suffixes) >= 2 else path.suffix.lower()


def check_log_path(path: Path, flag: str = "--log", fd: bool = False) -> None:
    """A suffix python-can writes; on the CAN FD bus (`fd`) one whose format keeps the FD and BRS flags."""
    suffix = log_suffix(path)
    if suffix not in FORMATS:
        raise LogError(f"{flag} {path}: the suffix must be one of {', '.join(FORMATS)} (python-can's), optionally .gz")
    if path.suffix.lower() == COMPRESSED and suffix in UNCOMPRESSIBLE:
        gzipped = ", ".join(f + COMPRESSED for f in FORMATS if f not in UNCOMPRESSIBLE)
        raise LogError(f"{flag} {path}: python-can cannot write {suffix} through gzip: drop the .gz (compressed "
                       f"formats: {gzipped})")  # fmt: skip
    if fd and suffix not in FD_FORMATS:
        raise LogError(f"{flag} {path}: python-can's {suffix} keeps no CAN FD flags: on the FD bus use one of "
                       f"{', '.join(FD_FORMATS)}")  # fmt: skip


def start_time_s() -> float:
    """The wall-clock time a log starts at: now, or SOURCE_DATE_EPOCH (reproducible logs) when it is set."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    if epoch is None:
        return time.time()
    try:
        seconds = int(epoch)
    except ValueError:
        raise LogError(f"SOURCE_DATE_EPOCH must be whole seconds since 1970, got '{epoch}'") from None
    if not 0 <= seconds <= LAST_EPOCH_S:
        raise LogError(f"SOURCE_DATE_EPOCH must be within 0..{LAST_EPOCH_S} (1970 to 9999), got '{epoch}'")
    return float(seconds)


def matches(frame_id: int, filters: Sequence[Mapping[str, int | bool]]) -> bool:
    """python-can's acceptance rule: any filter matching (id & mask == can_id & mask; inverted with `invert`)."""
    if not filters:
        return True
    for f in filters:
        same = (frame_id & f["can_mask"]) == (f["can_id"] & f["can_mask"])
        if same != bool(f.get(INVERT, False)):
            return True
    return False


class _AscWriter(can.ASCWriter):
    """python-can's ASC writer, with both header dates (`date`, `Begin Triggerblock`) the log's start and in
    Vector's am/pm form, which can-utils' asc2log reads back (with the en_US locale) as python-can does."""

    def __init__(self, file: Any, start_s: float) -> None:
        self.start = datetime.fromtimestamp(start_s)
        super().__init__(file)

    def _format_header_datetime(self, dt: datetime) -> str:
        start = self.start  # the writer's own clock (`dt`) is not the log's
        noon = "pm" if start.hour >= 12 else "am"
        return start.strftime(f"%a %b %d %I:%M:%S.{start.microsecond // 1000:03d} {noon} %Y")


def _writer(path: Path, start_s: float) -> can.io.generic.MessageWriter:
    if log_suffix(path) != ".asc":
        return can.Logger(str(path))
    if path.suffix.lower() == COMPRESSED:
        return _AscWriter(gzip.open(path, "wt", encoding="utf-8"), start_s)
    return _AscWriter(str(path), start_s)


class BusLog:
    def __init__(
        self, path: Path, channel: str = "can0", filters: Sequence[Mapping[str, int | bool]] = (),
        clock: str = "lockstep", note: str = "", fd: bool = False,
    ) -> None:  # fmt: skip
        """`note`: a line for the header of a format that has one (ASC: an event line beside the clock's); `fd`:
        the CAN FD bus's log (a format that keeps its flags)."""
        check_log_path(path, fd=fd)
        self.path = path
        self.start_s = start_time_s()
        self.start_mono = time.monotonic()  # the same instant on the monotonic clock (real time counts from it)
        try:
            self.writer = _writer(path, self.start_s)
        except OSError as exc:
            raise LogError(f"--log {path}: {exc.strerror}") from None
        except ImportError as exc:  # .mf4 without asammdf
            raise LogError(f"--log {path}: {exc} (pip install 'shuttle-hil[logs]')") from None
        if isinstance(self.writer, can.ASCWriter):
            self.writer.log_event(f"shuttle-hil {_CLOCK_NOTE.get(clock, clock)}", self.start_s)
            if note:
                self.writer.log_event(f"shuttle-hil {note}", self.start_s)
        self.channel = channel
        self.filters = tuple(filters)
        self.frames = 0
        self._flush_at = time.monotonic() + FLUSH_EVERY_S

    def write(self, msg: can.Message, t_s: float, is_rx: bool) -> None:
        """One frame at the bench's time `t_s` (s from the run's start), unless the filters leave it out."""
        if not matches(msg.arbitration_id, self.filters):
            return
        out = copy.copy(msg)
        out.timestamp, out.is_rx, out.channel = self.start_s + t_s, is_rx, self.channel
        self.writer.on_message_received(out)
        self.frames += 1
        if (now := time.monotonic()) >= self._flush_at:
            self._flush_at = now + FLUSH_EVERY_S
            self.flush()

    def flush(self) -> None:
        """What has been written so far handed to the operating system, where a format allows it."""
        writer = self.writer
        if isinstance(writer, can.BLFWriter):  # python-can's own steps of its `stop`, before it (BLF has no flush):
            writer._flush()  # the frames so far as a container, and the header with the log's start time and size
            end = writer.file.tell()  # so far (else a killed run's log would have no time base for its frames)
            writer.file.seek(0)
            writer._write_header(end)
            writer.file.seek(end)
        file = getattr(writer, "file", None)
        if file is not None and not isinstance(writer, can.MF4Writer):
            file.flush()  # a text or binary file; a gzip file flushes its deflate stream (Z_SYNC_FLUSH)

    def close(self) -> None:
        if isinstance(self.writer, can.SqliteWriter):
            # python-can 4.6's SQLite writer drops what is still queued when stopped in the middle of a batch:
            # let its thread take every frame first
            deadline = time.monotonic() + SQLITE_DRAIN_S
            while not self.writer.buffer.empty() and time.monotonic() < deadline:
                time.sleep(0.01)
        self.writer.stop()
