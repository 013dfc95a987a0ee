"""Reading a file a user names (a cycle, a vehicle, a motor table, a journal, a key file, a report's input, a
log): a regular file only, refused before it is opened when it is a device, a FIFO or a directory (so that
`/dev/zero` is not read until the machine runs out of memory), and no more than a bound, even a file that grows
while it is read."""

from __future__ import annotations

import os
import stat
from pathlib import Path


class RefusedFileError(ValueError):
    """Why a file is not read, as a clause for the caller's own line (`{what} {path}: {reason}`)."""


def read_regular(path: Path, max_bytes: int | None, what: str) -> bytes:
    """The bytes of `path`, a regular file of at most `max_bytes` (None: any size); `what` names such a file
    ("a cycle file") in the reason. OSError (a missing file, no permission) is the caller's to word."""
    info = os.stat(path)
    if not stat.S_ISREG(info.st_mode):
        raise RefusedFileError("not a regular file")
    if max_bytes is not None and info.st_size > max_bytes:
        raise RefusedFileError(f"{info.st_size} bytes, more than {what} holds ({max_bytes} at most)")
    with open(path, "rb") as f:
        data = f.read() if max_bytes is None else f.read(max_bytes + 1)
    if max_bytes is not None and len(data) > max_bytes:
        raise RefusedFileError(f"more than {what} holds ({max_bytes} bytes at most)")
    return data
