"""Files a user names. Read (a cycle, a vehicle, a motor table, a journal, a key file, a report's input): a
regular file only, refused before it is opened when it is a device, a FIFO or a directory (so that `/dev/zero`
is not read until the machine runs out of memory), and no more than a bound, even a file that grows while it is
read. Written (`--out`, `--signals`, ...): checked before any work, so that a refusal comes first and writes
nothing."""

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


def unwritable(path: Path) -> str | None:
    """Why an output file cannot be written, to follow its name ("x is a directory (name a file)", "x: no
    directory d to write into"), or None."""
    folder = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        return f"{path} is a directory (name a file)"
    if not folder.is_dir() or not os.access(folder, os.W_OK):
        return f"{path}: no directory {folder} to write into"
    return None
