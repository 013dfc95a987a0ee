"""Files a user names. Read (a cycle, a vehicle, a motor table, a journal, a key file, a report's input): a
regular file only, refused before it is opened when it is a device, a FIFO or a directory (so that `/dev/zero`
is not read until the machine runs out of memory), and no more than a bound, even a file that grows while it is
read. Written (`--out`, `--signals`, ...): checked before any work, so that a refusal comes first and writes
nothing."""

from __future__ import annotations

import os
import stat
from collections.abc import Callable
from pathlib import Path


class RefusedFileError(ValueError):
    """Why a file is not read, as a clause for the caller's own line (`{what} {path}: {reason}`)."""


def read_regular(path: Path, max_bytes: int, what: str, check: Callable[[os.stat_result], None] | None = None) -> bytes:
    """The bytes of `path`, a regular file of at most `max_bytes`; `what` names such a file ("a cycle file") in
    the reason; `check` sees its status first (the key file's mode). Opened without blocking and then examined
    (fstat), so a FIFO is refused even if it took the file's place after a look at the name. OSError (a missing
    file, no permission) is the caller's to word."""
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_NOCTTY | os.O_CLOEXEC)
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise RefusedFileError("not a regular file")
        if check is not None:
            check(info)
        if info.st_size > max_bytes:
            raise RefusedFileError(f"{info.st_size} bytes, more than {what} holds ({max_bytes} at most)")
        chunks, left = [], max_bytes + 1
        while left > 0 and (chunk := os.read(fd, min(left, 1 << 20))):
            chunks.append(chunk)
            left -= len(chunk)
    finally:
        os.close(fd)
    data = b"".join(chunks)
    if len(data) > max_bytes:
        raise RefusedFileError(f"more than {what} holds ({max_bytes} bytes at most)")
    return data


def unwritable(path: Path) -> str | None:
    """Why an output file cannot be written, to follow its name ("x is a directory (name a file)", "x: no
    directory d to write into"), or None."""
    folder = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        return f"{path} is a directory (name a file)"
    if not folder.is_dir() or not os.access(folder, os.W_OK):
        return f"{path}: no directory {folder} to write into"
    if path.exists() and not path.is_file() and str(path) != os.devnull:
        return f"{path}: not a regular file (a device or a FIFO: name a file)"
    if path.exists() and not os.access(path, os.W_OK):
        return f"{path}: may not be written"
    return None
