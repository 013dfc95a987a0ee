"""A Linux guest with kernel SocketCAN (vcan0, vcan1) for the bench, where this host's kernel has no CAN.

QEMU (TCG; `-cpu max`, or numpy dies of SIGILL) boots the installed Debian
kernel with this machine's own root over virtio-9p, read-write, and an init
script of ours as PID 1.  The script mounts what the initramfs left out, brings
up vcan0 and vcan1 with `vcan-setup.sh`, runs the command in the caller's
directory with the caller's environment (and SHUTTLE_HIL_GUEST=1), writes its
exit code into a directory both sides see, and powers the guest off.  The
command's stdout comes back over the first serial port (the console), its
stderr over the second (a file followed as it grows).

The initramfs is our own, built once per kernel into the cache directory with
the 9p modules in it (`mkinitramfs -d`, the system's configuration copied and
never changed).  KVM is not used: a KVM guest hung at boot on this machine kind.
"""

from __future__ import annotations

import collections
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

CHANNELS = ("vcan0", "vcan1")
GUEST_ENV = "SHUTTLE_HIL_GUEST"  # set to 1 in the guest: a socketcan test that cannot run there fails
INITRD_MODULES = ("9p", "9pnet", "9pnet_virtio", "virtio_pci")
UP, DONE = "@@shuttle-hil-guest: up@@", "@@shuttle-hil-guest: done@@"
SETUP_SCRIPT = Path(__file__).with_name("vcan-setup.sh")
CONSOLE_TAIL_LINES = 15


class GuestError(Exception):
    """The guest cannot be had or did not run the command: one line (and the console's tail, if any)."""

    def __init__(self, message: str, console: list[str] | None = None) -> None:
        super().__init__(message)
        self.console = console or []


class GuestUnavailableError(GuestError):
    """What the guest needs is missing here: the message names the apt package."""


@dataclass(frozen=True)
class Tools:
    qemu: str
    kernel: Path
    version: str  # the kernel's release, its modules' directory under /lib/modules
    mkinitramfs: str


def find_tools() -> Tools:
    """QEMU, a kernel with the vcan module, and mkinitramfs, or the apt package that provides the missing one."""
    qemu = shutil.which("qemu-system-x86_64")
    if qemu is None:
        raise GuestUnavailableError("qemu-system-x86_64 is not installed (apt install qemu-system-x86)")
    kernels = sorted(
        (k for k in Path("/boot").glob("vmlinuz-*") if _has_vcan(k.name.removeprefix("vmlinuz-"))),
        key=lambda k: k.stat().st_mtime,
    )
    if not kernels:
        raise GuestUnavailableError("no kernel with the vcan module in /boot (apt install linux-image-amd64)")
    kernel = kernels[-1]
    if not os.access(kernel, os.R_OK):
        raise GuestUnavailableError(f"cannot read {kernel} (run as root, or make it readable)")
    mkinitramfs = shutil.which("mkinitramfs")
    if mkinitramfs is None or not Path("/etc/initramfs-tools").is_dir():
        raise GuestUnavailableError("mkinitramfs is not installed (apt install initramfs-tools)")
    return Tools(qemu, kernel, kernel.name.removeprefix("vmlinuz-"), mkinitramfs)


def _has_vcan(version: str) -> bool:
    return any((Path("/lib/modules") / version / "kernel/drivers/net/can").glob("vcan.ko*"))


def cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "shuttle-hil" / "guest"


def initrd(tools: Tools, cache: Path) -> Path:
    """The guest's initramfs: the system's configuration with only the modules a 9p root needs; built once."""
    out = cache / f"initrd-{tools.version}.img"
    if out.exists() and out.stat().st_mtime >= tools.kernel.stat().st_mtime:
        return out
    cache.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=cache) as tmp:
        conf = Path(tmp) / "conf"
        shutil.copytree("/etc/initramfs-tools", conf, symlinks=True)
        settings = (conf / "initramfs.conf").read_text()
        (conf / "initramfs.conf").write_text(re.sub(r"(?m)^MODULES=.*$", "", settings) + "\nMODULES=list\n")
        (conf / "modules").write_text("\n".join(INITRD_MODULES) + "\n")
        built = Path(tmp) / "initrd.img"
        done = subprocess.run(
            [tools.mkinitramfs, "-d", str(conf), "-o", str(built), tools.version], capture_output=True, text=True
        )
        if done.returncode != 0 or not built.exists():
            last = (done.stderr.strip().splitlines() or ["no output"])[-1]
            raise GuestUnavailableError(f"mkinitramfs failed for kernel {tools.version}: {last}")
        built.replace(out)
    return out


def init_script(cmd: list[str], cwd: Path, env: dict[str, str], shared: Path) -> str:
    """PID 1 of the guest: mounts, vcan0 and vcan1, the command with its streams on the serial ports, power off."""
    exports = "\n".join(
        f"export {k}={shlex.quote(v)}" for k, v in sorted(env.items()) if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", k)
    )
    vcan = " ".join(CHANNELS)
    return f"""#!/bin/sh
# PID 1 of the shuttle-hil guest, written by hil/bench/guest.py for one command
PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
mountpoint -q /proc || mount -t proc proc /proc
mountpoint -q /sys || mount -t sysfs sys /sys
mountpoint -q /dev || mount -t devtmpfs dev /dev
mkdir -p /dev/pts /dev/shm
mountpoint -q /dev/pts || mount -t devpts devpts /dev/pts
mountpoint -q /dev/shm || mount -t tmpfs shm /dev/shm
echo 1 > /proc/sys/kernel/printk
stty -F /dev/ttyS0 -onlcr 2>/dev/null
stty -F /dev/ttyS1 -onlcr 2>/dev/null
ip link set lo up
for c in {vcan}; do
    if ! sh {shlex.quote(str(SETUP_SCRIPT))} "$c" >/dev/null 2>{shlex.quote(str(shared / "setup.err"))}; then
        echo "cannot bring up $c in the guest: $(tail -n 1 {shlex.quote(str(shared / "setup.err"))})" \\
            > {shlex.quote(str(shared / "error"))}
        echo o > /proc/sysrq-trigger
        sleep 60
    fi
done
{exports}
export {GUEST_ENV}=1
cd {shlex.quote(str(cwd))} || exit 1
echo "{UP}"
{shlex.join(cmd)} </dev/null >/dev/ttyS0 2>/dev/ttyS1
echo $? > {shlex.quote(str(shared / "rc"))}
sync
echo "{DONE}"
sleep 1  # the serial port drains what is queued: sysrq's header would be printed past it, amid the output
echo o > /proc/sysrq-trigger
sleep 60
"""


def qemu_argv(tools: Tools, initrd_path: Path, script: Path, stderr_file: Path, memory_mb: int, cpus: int) -> list[str]:
    append = (
        "root=hostroot rootfstype=9p rootflags=trans=virtio,version=9p2000.L,msize=262144,cache=loose rw "
        f"init={script} console=ttyS0 quiet panic=-1"
    )
    return [
        tools.qemu, "-accel", "tcg", "-cpu", "max", "-m", str(memory_mb), "-smp", str(cpus),
        "-display", "none", "-monitor", "none", "-no-reboot", "-nic", "none",
        "-serial", "stdio", "-serial", f"file:{stderr_file}",
        "-kernel", str(tools.kernel), "-initrd", str(initrd_path),
        "-virtfs", "local,path=/,mount_tag=hostroot,security_model=none,multidevs=remap",
        "-append", append,
    ]  # fmt: skip


class _Console:
    """The guest's console: boot lines kept for an error message, then the command's output passed on as it
    comes (a chunk at a time: a progress line need not end), up to the end marker."""

    def __init__(self, stream, out: TextIO) -> None:
        self.tail: collections.deque[str] = collections.deque(maxlen=CONSOLE_TAIL_LINES)
        self.up = threading.Event()
        self.done = threading.Event()
        self.up_at: float | None = None
        self._out = out
        self._thread = threading.Thread(target=self._read, args=(stream.fileno(),), name="guest-console", daemon=True)
        self._thread.start()

    def _read(self, fd: int) -> None:
        pending = b""
        up, done = UP.encode() + b"\n", DONE.encode()  # the end marker follows the output as it ends
        while chunk := os.read(fd, 65536):
            pending = (pending + chunk).replace(b"\r\n", b"\n")
            if self.done.is_set():
                continue
            if not self.up.is_set():
                if up not in pending:
                    *lines, pending = pending.split(b"\n")
                    self.tail.extend(line.decode("utf-8", errors="replace").rstrip("\r") for line in lines)
                    continue
                pending = pending.split(up, 1)[1]
                self.up_at = time.monotonic()
                self.up.set()
            if done in pending:
                self._write(pending.split(done, 1)[0].decode("utf-8", errors="replace"))
                self.done.set()
                continue
            keep = _partial_suffix(pending, done)  # a marker may be cut between two chunks
            self._write(pending[: len(pending) - keep].decode("utf-8", errors="replace"))
            pending = pending[len(pending) - keep :]

    def _write(self, text: str) -> None:
        if text:
            self._out.write(text.replace("\r", ""))
            self._out.flush()

    def join(self) -> None:
        self._thread.join(2.0)


def _partial_suffix(data: bytes, marker: bytes) -> int:
    """The length of the longest end of `data` that begins `marker` (0 if none)."""
    for k in range(min(len(marker) - 1, len(data)), 0, -1):
        if data.endswith(marker[:k]):
            return k
    return 0


class _Follower:
    """A file the guest writes through its second serial port, passed on as it grows."""

    def __init__(self, path: Path, out: TextIO) -> None:
        self._path, self._out = path, out
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._follow, name="guest-stderr", daemon=True)
        self._thread.start()

    def _follow(self) -> None:
        offset = 0
        while True:
            stopping = self._stop.is_set()
            try:
                with self._path.open("rb") as f:
                    f.seek(offset)
                    data = f.read()
            except FileNotFoundError:
                data = b""
            if data:
                offset += len(data)
                self._out.write(data.decode("utf-8", errors="replace").replace("\r\n", "\n"))
                self._out.flush()
            if stopping:
                return
            self._stop.wait(0.05)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(2.0)


@dataclass
class GuestRun:
    """What a finished guest run reports besides the command's exit code."""

    returncode: int
    boot_s: float  # from starting QEMU to the command's start


def run(
    cmd: list[str],
    *,
    cwd: Path | None = None,
    env: dict[str, str] | None = None,
    timeout_s: float = 900.0,
    boot_timeout_s: float = 180.0,
    memory_mb: int = 4096,
    cpus: int = 2,
    stdout: TextIO | None = None,
    stderr: TextIO | None = None,
) -> GuestRun:
    """Boot the guest, run `cmd` in it, stream its output, power it off; the command's exit code.

    `timeout_s` bounds the command (from its start), `boot_timeout_s` the boot.
    QEMU is killed on every way out, Ctrl-C and SIGTERM included (both raise
    KeyboardInterrupt here, after the guest is gone, unless SIGTERM already has a handler)."""
    if not cmd:
        raise GuestError("no command to run in the guest")
    if not SETUP_SCRIPT.is_file():
        raise GuestUnavailableError(f"{SETUP_SCRIPT} is missing: the package is installed without its data")
    tools = find_tools()
    cache = cache_dir()
    initrd_path = initrd(tools, cache)  # makes the cache directory
    with tempfile.TemporaryDirectory(prefix="run-", dir=cache) as tmp:
        shared = Path(tmp)
        script = shared / "init.sh"
        script.write_text(init_script(cmd, (cwd or Path.cwd()).resolve(), dict(env or os.environ), shared))
        script.chmod(0o755)
        stderr_file = shared / "stderr"
        stderr_file.touch()
        argv = qemu_argv(tools, initrd_path, script, stderr_file, memory_mb, cpus)
        return _boot(argv, shared, stdout or sys.stdout, stderr or sys.stderr, timeout_s, boot_timeout_s)


def _boot(argv: list[str], shared: Path, out: TextIO, err: TextIO, timeout_s: float, boot_timeout_s: float) -> GuestRun:
    started = time.monotonic()
    previous = _sigterm_raises() if _sigterm_unhandled() else None
    qemu = subprocess.Popen(
        argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True
    )
    console = _Console(qemu.stdout, out)
    follower = _Follower(shared / "stderr", err)
    try:
        _wait(qemu, console, started, timeout_s, boot_timeout_s)
    finally:
        if qemu.poll() is None:
            qemu.kill()
        qemu.wait()
        console.join()
        follower.stop()
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    boot_s = (console.up_at or time.monotonic()) - started
    if (shared / "error").exists():
        raise GuestError((shared / "error").read_text().strip(), list(console.tail))
    rc = shared / "rc"
    if not rc.exists():
        what = "stopped before the command finished" if console.up.is_set() else "did not boot"
        raise GuestError(f"the guest {what} (QEMU exit status {qemu.returncode})", list(console.tail))
    return GuestRun(int(rc.read_text().strip() or "1"), boot_s)


def _wait(qemu: subprocess.Popen, console: _Console, started: float, timeout_s: float, boot_timeout_s: float) -> None:
    while qemu.poll() is None:
        now = time.monotonic()
        if not console.up.is_set() and now - started > boot_timeout_s:
            raise GuestError(f"the guest did not boot within {boot_timeout_s:.0f} s", list(console.tail))
        if console.up_at is not None and now - console.up_at > timeout_s:
            raise GuestError(f"the command ran past --timeout {timeout_s:.0f} s; the guest was stopped")
        try:
            qemu.wait(0.2)
        except subprocess.TimeoutExpired:
            pass


def _sigterm_unhandled() -> bool:
    """SIGTERM would kill this process outright, leaving QEMU behind (the command line handles it itself)."""
    main_thread = threading.current_thread() is threading.main_thread()
    return main_thread and signal.getsignal(signal.SIGTERM) is signal.SIG_DFL


def _sigterm_raises():
    def handler(signum, frame):
        raise KeyboardInterrupt

    return signal.signal(signal.SIGTERM, handler)
