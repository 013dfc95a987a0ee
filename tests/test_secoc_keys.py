"""The SecOC key file (hil/bench/secoc_keys.py) and the flags that take it: a good file's keys, every bad one
refused in one line naming the file and what is wrong."""

from __future__ import annotations

import os
import stat
import subprocess
import sys

import pytest

from firmware_model.wire_layout import SECOC_SENDERS
from hil.bench.secoc_keys import KeyFileError, key_file_text, load_keys, new_key_file

KEYS = {sender: bytes([i]) * 16 for i, sender in enumerate(SECOC_SENDERS, start=1)}


def key_file(tmp_path, text: str | bytes, mode: int = 0o600):
    path = tmp_path / "keys.toml"
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    path.chmod(mode)
    return path


def test_a_key_file_gives_every_senders_key(tmp_path):
    assert load_keys(key_file(tmp_path, key_file_text(KEYS))) == KEYS


def test_a_new_key_file_is_the_owners_alone_and_of_distinct_random_keys(tmp_path):
    path = tmp_path / "new.toml"
    keys = new_key_file(path)
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert load_keys(path) == keys and len(set(keys.values())) == len(SECOC_SENDERS)
    with pytest.raises(KeyFileError, match="File exists"):
        new_key_file(path)
    assert load_keys(path) == keys  # not overwritten


def _without(sender: str) -> str:
    return "\n".join(line for line in key_file_text(KEYS).splitlines() if not line.startswith(sender + " "))


@pytest.mark.parametrize(
    ("text", "mode", "error"),
    [
        (key_file_text(KEYS), 0o644, r"readable by others \(mode 0644\): chmod 600"),
        (key_file_text(KEYS), 0o640, "readable by others"),
        (b"\xff\xfe\x00binary", 0o600, "not TOML"),
        ("[keys\nVCU = 1", 0o600, "not TOML"),
        ("VCU = '00'", 0o600, r"needs one \[keys\] table"),
        (key_file_text(KEYS) + "[other]\n", 0o600, r"needs one \[keys\] table"),
        (key_file_text(KEYS) + 'INV_XX = "00"\n', 0o600, "no sender INV_XX"),
        (_without("INV_RL"), 0o600, "no key for INV_RL"),
        (key_file_text(KEYS).replace('BMS = "' + "03" * 16, 'BMS = "' + "03" * 15), 0o600,
         "BMS: a key is 32 hex digits .16 bytes., got 30"),
        (key_file_text(KEYS).replace('BMS = "' + "03" * 16, 'BMS = "' + "zz" * 16), 0o600, "BMS: not hexadecimal"),
        (key_file_text(KEYS).replace('BMS = "' + "03" * 16 + '"', "BMS = 3"), 0o600, "BMS: a key is a string"),
    ],
)  # fmt: skip
def test_a_bad_key_file_is_refused_naming_what_is_wrong(tmp_path, text, mode, error):
    with pytest.raises(KeyFileError, match=error) as info:
        load_keys(key_file(tmp_path, text, mode))
    assert str(tmp_path / "keys.toml") in str(info.value) and "\n" not in str(info.value)


def test_what_is_not_a_regular_key_file_is_refused_without_reading_it(tmp_path):
    with pytest.raises(KeyFileError, match="No such file"):
        load_keys(tmp_path / "missing.toml")
    with pytest.raises(KeyFileError, match="not a regular file"):
        load_keys(tmp_path)
    if os.path.exists("/dev/zero"):
        with pytest.raises(KeyFileError, match="not a regular file"):
            load_keys(__import__("pathlib").Path("/dev/zero"))
    big = key_file(tmp_path, key_file_text(KEYS) + "#" * 70_000 + "\n")
    with pytest.raises(KeyFileError, match="more than a key file holds"):
        load_keys(big)


def _cli(*args: str, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "hil.cli", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=300, check=False)  # fmt: skip


def test_the_flags_refuse_secoc_without_fd_and_a_bad_key_file_in_one_line(tmp_path):
    good, bad = key_file(tmp_path, key_file_text(KEYS)), tmp_path / "bad.toml"
    bad.write_text(key_file_text(KEYS))
    bad.chmod(0o644)
    for args, error in (
        (("compare", "--duration", "1", "--secoc", str(good)), "--secoc needs --fd"),
        (("faults", "--faults", "attacks", "--duration", "30", "--secoc", str(good)), "--secoc needs --fd"),
        (("compare", "--duration", "1", "--fd", "--secoc", str(bad)), "readable by others"),
        (("plant", "--duration", "1", "--fd", "--secoc", str(tmp_path / "none.toml")), "No such file"),
        (("compare", "--duration", "1", "--fd", "--log", str(tmp_path / "x.csv")), "keeps no CAN FD flags"),
    ):
        run = _cli(*args)
        assert run.returncode == 2, (args, run.stderr)
        assert error in run.stderr and len(run.stderr.strip().splitlines()) == 1, run.stderr


def test_secoc_keys_writes_a_key_file_the_runs_take(tmp_path):
    run = _cli("secoc-keys", "--out", str(tmp_path / "k.toml"))
    assert run.returncode == 0, run.stderr
    assert set(load_keys(tmp_path / "k.toml")) == set(SECOC_SENDERS)
    again = _cli("secoc-keys", "--out", str(tmp_path / "k.toml"))
    assert again.returncode == 2 and "File exists" in again.stderr
