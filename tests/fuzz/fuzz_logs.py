"""atheris harness: the bus log readers `replay` uses (`hil.bench.log_read.read_log`: python-can's reader of each
suffix, the torn-tail handling of text, gzip and BLF logs) on hostile files.

Input: one byte choosing the file's suffix (`hil.bench.log_read.SUFFIXES`: every format `replay` reads and each
text one gzipped), then the file's bytes (written to a file of this process's, removed after each input).

Invariants (an AssertionError "invariant broken: ..." is a finding; any other exception too): read_log returns a
log or raises ReplayError (its one-line error), nothing else; a log read has at least one frame, each with a
finite time stamp, an identifier its kind can carry (11 or 29 bits) and at most 64 data bytes (8 if classical);
`torn` is None or one line; no exception reported as unraisable (a traceback on stderr: a reader's `__del__`);
nothing left in the temporary folder (this process's own, emptied after each input)."""

from __future__ import annotations

import contextlib
import logging
import math
import os
import shutil
import sys
import tempfile
from pathlib import Path

import atheris

with contextlib.suppress(ImportError):  # imported before the block, so not instrumented: what python-can's MF4
    import asammdf  # noqa: F401  reader brings in (asammdf, pandas, numpy), instrumented, takes minutes to import

with atheris.instrument_imports():
    from hil.bench.log_read import SUFFIXES, ReplayError, read_log

WORK = Path("/dev/shm" if os.path.isdir("/dev/shm") else tempfile.gettempdir())  # memory, where it can be
HERE = WORK / f"shuttle-hil-fuzz-logs-{os.getpid()}"  # the input's file and the temporary folder (HERE/tmp)
UNRAISABLE: list[str] = []  # what sys.unraisablehook saw during an input


def broken(what: str) -> None:
    raise AssertionError(f"invariant broken: {what}")


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        path.unlink(missing_ok=True)


def _running(pid: str) -> bool:
    """Whether the harness of that pid may still be running (a process of another user's counts)."""
    try:
        os.kill(int(pid), 0)
    except (ValueError, ProcessLookupError):
        return False
    except PermissionError:
        return True
    return True


def test_one_input(data: bytes) -> None:
    if not data:
        return
    path = HERE / f"log{SUFFIXES[data[0] % len(SUFFIXES)]}"
    path.write_bytes(data[1:])
    try:
        log = read_log(path)
    except ReplayError as exc:
        if len(str(exc).splitlines()) > 1:
            broken(f"a ReplayError of several lines: {str(exc)[:200]!r}")
        return
    finally:
        path.unlink()
        left = os.listdir(tempfile.gettempdir())
        for name in left:
            _remove(Path(tempfile.gettempdir(), name))
        if left:
            broken(f"left in the temporary folder: {left}")
        if UNRAISABLE:
            said = "; ".join(UNRAISABLE)
            UNRAISABLE.clear()
            broken(f"an unraisable exception (a traceback on stderr): {said}")
    if not log.frames:
        broken("a log read with no frame")
    if log.torn is not None and len(log.torn.splitlines()) > 1:
        broken(f"torn of several lines: {log.torn[:200]!r}")
    for m in log.frames:
        if isinstance(m.timestamp, bool) or not isinstance(m.timestamp, float | int) or not math.isfinite(m.timestamp):
            broken(f"frame stamped {m.timestamp!r}")
        if not isinstance(m.arbitration_id, int) or not 0 <= m.arbitration_id < (1 << (29 if m.is_extended_id else 11)):
            broken(f"identifier {m.arbitration_id!r} (extended {m.is_extended_id})")
        if len(m.data) > (64 if m.is_fd else 8):
            broken(f"{len(m.data)} data bytes in a {'CAN FD' if m.is_fd else 'classical'} frame")


if __name__ == "__main__":
    logging.disable(logging.CRITICAL)  # python-can's readers warn on every line they skip
    for stale in WORK.glob("shuttle-hil-fuzz-logs-*"):  # a killed run's (libFuzzer ends without Python's atexit)
        if stale == HERE or not _running(stale.name.rsplit("-", 1)[-1]):
            _remove(stale)
    (HERE / "tmp").mkdir(parents=True)
    tempfile.tempdir = str(HERE / "tmp")
    sys.unraisablehook = lambda unraisable: UNRAISABLE.append(f"{unraisable.exc_type.__name__} in {unraisable.object}")
    launcher = os.environ.get("SHUTTLE_HIL_FUZZ_LAUNCHER", sys.argv[0])  # what libFuzzer's -merge=1 runs again
    atheris.Setup([launcher, *sys.argv[1:]], test_one_input)
    atheris.Fuzz()
