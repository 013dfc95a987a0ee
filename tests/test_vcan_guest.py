"""`shuttle-hil vcan-guest`: the QEMU guest that gives this machine kernel SocketCAN.

The tests that boot a guest need qemu-system-x86, linux-image-amd64 and
initramfs-tools (`.ci/run` installs them) and take 15-30 s each.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from hil.bench import guest
from hil.cli.main import EXIT_BAD_INPUT, EXIT_GUEST, EXIT_INTERRUPTED, EXIT_TERMINATED, main


def _guest_unavailable() -> str | None:
    try:
        guest.find_tools()
    except guest.GuestUnavailableError as exc:
        return str(exc)
    return None


needs_guest = pytest.mark.skipif(_guest_unavailable() is not None, reason=str(_guest_unavailable()))
# under pytest-xdist these tests share one worker: each checks that no guest is left running, which another
# worker's guest would break
pytestmark = pytest.mark.xdist_group("vcan-guest")


def _guests_running() -> list[int]:
    """PIDs of QEMU processes started by the runner (their command lines name its run directory)."""
    pids = []
    for proc in Path("/proc").iterdir():
        try:
            cmdline = (proc / "cmdline").read_bytes()
        except OSError:
            continue
        if b"qemu-system-x86_64" in cmdline and b"shuttle-hil/guest/run-" in cmdline:
            pids.append(int(proc.name))
    return pids


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(["vcan-guest", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_no_command_is_a_one_line_usage_error(capsys):
    code, _out, err = _run(capsys)
    assert code == EXIT_BAD_INPUT and len(err.strip().splitlines()) == 1 and "give the command" in err


def test_missing_qemu_is_one_line_naming_its_apt_package(capsys, monkeypatch, tmp_path):
    monkeypatch.setenv("PATH", str(tmp_path))
    code, _out, err = _run(capsys, "--", "true")
    assert code == EXIT_BAD_INPUT and len(err.strip().splitlines()) == 1
    assert "apt install qemu-system-x86" in err


def test_missing_mkinitramfs_is_one_line_naming_its_apt_package(capsys, monkeypatch, tmp_path):
    fake = tmp_path / "qemu-system-x86_64"
    fake.write_text("#!/bin/sh\nexit 1\n")
    fake.chmod(0o755)
    monkeypatch.setenv("PATH", str(tmp_path))
    code, _out, err = _run(capsys, "--", "true")
    assert code == EXIT_BAD_INPUT and len(err.strip().splitlines()) == 1
    assert "apt install initramfs-tools" in err or "apt install linux-image-amd64" in err


@needs_guest
def test_the_guest_has_vcan0_and_vcan1_runs_in_the_callers_directory_streams_both_outputs_and_passes_the_status(
    capsys, tmp_path, monkeypatch
):
    """One boot for what one command can show (each boot is half a minute)."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("SHUTTLE_HIL_PROBE", "it's here")
    command = 'ip -br link show type vcan; pwd; echo "$SHUTTLE_HIL_PROBE $SHUTTLE_HIL_GUEST"; echo to-stderr >&2'
    command += "; exit 7"
    code, out, err = _run(capsys, "--", "sh", "-c", command)
    assert code == 7
    links, rest = out.splitlines()[:2], out.splitlines()[2:]
    assert [line.split()[0] for line in links] == ["vcan0", "vcan1"] and all("UP" in line for line in links)
    assert rest == [str(tmp_path.resolve()), "it's here 1"]
    assert err.strip() == "to-stderr"
    assert not _guests_running()


@needs_guest
def test_a_command_past_its_timeout_stops_the_guest_with_one_line_and_exit_6(capsys):
    code, _out, err = _run(capsys, "--timeout", "3", "--", "sleep", "600")
    assert code == EXIT_GUEST
    assert len(err.strip().splitlines()) == 1 and "ran past --timeout 3 s" in err
    assert not _guests_running()


@needs_guest
def test_a_guest_that_does_not_boot_in_time_is_reported_with_exit_6(capsys):
    code, _out, err = _run(capsys, "--boot-timeout", "1", "--", "true")
    assert code == EXIT_GUEST and err.strip().splitlines()[-1].endswith("did not boot within 1 s")
    assert not _guests_running()


@needs_guest
@pytest.mark.parametrize(
    ("sig", "code", "said"),
    [(signal.SIGINT, EXIT_INTERRUPTED, "interrupted"), (signal.SIGTERM, EXIT_TERMINATED, "terminated")],
    ids=["ctrl-c", "sigterm"],
)
def test_an_interrupt_or_a_termination_powers_the_guest_off_with_its_exit_code(sig, code, said):
    script = os.path.join(os.path.dirname(sys.executable), "shuttle-hil")
    proc = subprocess.Popen(
        [script, "vcan-guest", "--", "sh", "-c", "echo ready; sleep 600"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        assert proc.stdout.readline().strip() == "ready"  # the guest is up and the command running
        proc.send_signal(sig)
        _out, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == code and err.strip() == f"shuttle-hil: {said}"
    assert not _guests_running()
