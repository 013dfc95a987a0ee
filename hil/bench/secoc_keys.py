"""The SecOC key file: one AES-128 key per sender of secured messages (`firmware_model.wire_layout.SECOC_SENDERS`).

TOML, a `[keys]` table of 32 hex digits per sender:

    # shuttle-hil SecOC keys (AES-128). Secret: mode 0600, never in a repository.
    [keys]
    VCU = "000102030405060708090a0b0c0d0e0f"
    DRIVER = "..."

A node loads the keys of the messages it sends and of those it checks. The file must be a regular file readable
by its owner alone (as ssh asks of a private key); anything else about it is one line naming the file and what is
wrong (`KeyFileError`, exit 2). `new_key_file` writes one of fresh random keys (`shuttle-hil secoc-keys`).
"""

from __future__ import annotations

import os
import secrets
import stat
import tomllib
from pathlib import Path

from firmware_model.secoc import KEY_BYTES
from firmware_model.wire_layout import SECOC_SENDERS
from plant.user_files import RefusedFileError, read_regular

MAX_BYTES = 64 * 1024  # a key file is a few hundred bytes: anything bigger is not one


class KeyFileError(ValueError):
    """The key file is missing, unreadable, too open, or not a complete set of keys; the message says which."""


def load_keys(path: Path) -> dict[str, bytes]:
    """Sender -> 16-byte key, every sender of `SECOC_SENDERS`."""
    def private(info: os.stat_result) -> None:  # the file read, not whatever the name points to after
        mode = stat.S_IMODE(info.st_mode)
        if mode & 0o077:
            raise KeyFileError(f"SecOC key file {path}: readable by others (mode {mode:04o}): chmod 600 {path}")

    try:
        data = read_regular(path, MAX_BYTES, "a key file", private)
    except RefusedFileError as exc:
        raise KeyFileError(f"SecOC key file {path}: {exc}") from None
    except OSError as exc:
        raise KeyFileError(f"SecOC key file {path}: {exc.strerror}") from None
    try:
        doc = tomllib.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise KeyFileError(f"SecOC key file {path}: not TOML ({exc})") from None
    table = doc.get("keys")
    if not isinstance(table, dict) or set(doc) != {"keys"}:
        raise KeyFileError(f"SecOC key file {path}: needs one [keys] table, of one key per sender")
    unknown = sorted(set(table) - set(SECOC_SENDERS))
    if unknown:
        raise KeyFileError(f"SecOC key file {path}: no sender {', '.join(unknown)} (senders: "
                           f"{', '.join(SECOC_SENDERS)})")  # fmt: skip
    missing = [s for s in SECOC_SENDERS if s not in table]
    if missing:
        raise KeyFileError(f"SecOC key file {path}: no key for {', '.join(missing)}")
    return {sender: _key(path, sender, table[sender]) for sender in SECOC_SENDERS}


def _key(path: Path, sender: str, value: object) -> bytes:
    digits = 2 * KEY_BYTES
    if not isinstance(value, str):
        raise KeyFileError(f"SecOC key file {path}: {sender}: a key is a string of {digits} hex digits")
    if len(value) != digits:
        raise KeyFileError(f"SecOC key file {path}: {sender}: a key is {digits} hex digits ({KEY_BYTES} bytes), "
                           f"got {len(value)}")  # fmt: skip
    try:
        return bytes.fromhex(value)
    except ValueError:
        raise KeyFileError(f"SecOC key file {path}: {sender}: not hexadecimal") from None


def key_file_text(keys: dict[str, bytes]) -> str:
    lines = ["# shuttle-hil SecOC keys (AES-128). Secret: mode 0600, never in a repository.", "[keys]"]
    return "\n".join([*lines, *(f'{sender} = "{keys[sender].hex()}"' for sender in SECOC_SENDERS), ""])


def new_key_file(path: Path) -> dict[str, bytes]:
    """A key file of fresh random keys (the OS's CSPRNG), created with mode 0600; an existing file is refused."""
    keys = {sender: secrets.token_bytes(KEY_BYTES) for sender in SECOC_SENDERS}
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except OSError as exc:
        raise KeyFileError(f"SecOC key file {path}: {exc.strerror}") from None
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        f.write(key_file_text(keys))
    return keys
