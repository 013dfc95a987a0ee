"""Processor in the loop: the ECU as Cortex-M4 firmware (`hil.ecu.target_build`) in QEMU, a node on the bus.

`PilVcu` is a firmware VCU for the bench: its `node_logic()` starts
`qemu-system-arm -machine mps2-an386` on the ELF and bridges python-can frames
to it through two FIFOs the firmware reaches by semihosting.  The node's frames
are held until HIL_TICK's, then sent in one request; the firmware judges them,
files them, and on an accepted tick steps and answers (`firmware_model/c/target/main.c`).
QEMU runs with `-icount shift=0`: one instruction is one nanosecond of virtual
time, so SysTick on the 25 MHz processor clock counts one per 40 instructions,
whatever the host does; each reply carries the counts of the request's work.
A firmware that faults (its HardFault handler reports the PC and exits 3) or
stops answering raises `FirmwareError`, a `PeerLostError` (exit 3).
"""

from __future__ import annotations

import contextlib
import os
import re
import select
import shutil
import signal
import struct
import subprocess
import tempfile
import time
from pathlib import Path

import can

from dbc import transport_ids
from dbc.cbuild import tool
from firmware_model.secoc_port import FdBus
from firmware_model.wire_layout import SECOC_SENDERS
from firmware_model.wire_rx import Rejection
from hil.bench.clock import END, PEER_TIMEOUT_S, START, TICK, PeerLostError
from hil.bench.frames import FRAME_BRS, FRAME_FDF, MAX_DLEN, frame, frame_flags
from hil.ecu.target_build import PROTOCOL, Firmware, words

QEMU_PACKAGE = "qemu-system-arm"
QEMU_FLAGS = ("-machine", "mps2-an386", "-cpu", "cortex-m4", "-nographic", "-monitor", "none", "-serial", "none",
              "-semihosting-config", "enable=on,target=native", "-icount", "shift=0")  # fmt: skip
SYSTICK_HZ = 25_000_000  # mps2-an386's processor clock, which SysTick counts
INSTRUCTIONS_PER_COUNT = 1_000_000_000 // SYSTICK_HZ  # -icount shift=0: 1 ns per instruction
COMMANDS = {name: i for i, name in enumerate(PROTOCOL.commands, start=1)}
REQUEST = struct.Struct(f"<{words(PROTOCOL.request)}I")
REPLY = struct.Struct(f"<{words(PROTOCOL.reply)}I")
STATS = struct.Struct(f"<{words(PROTOCOL.stats)}I")
FRAME = struct.Struct(f"<IBBxx{MAX_DLEN}s")  # can_frame_t: id, dlc, flags, reserved, data
ROOM = PROTOCOL.max_frames * FRAME.size
START_TIMEOUT_S = 30.0  # QEMU up and the firmware's FIFOs open


class FirmwareError(PeerLostError):
    """The firmware faulted, exited or stopped answering; the message says which (and the PC of a fault)."""


def _encode(msg: can.Message) -> bytes:
    data = bytes(msg.data)
    return FRAME.pack(msg.arbitration_id, min(len(data), 255), frame_flags(msg), data[:MAX_DLEN])


def _decode(raw: bytes) -> can.Message:
    fid, dlc, flags, data = FRAME.unpack(raw)
    return frame(fid, data[:dlc], fd=bool(flags & FRAME_FDF), brs=bool(flags & FRAME_BRS))


def _fifo_parent() -> str | None:
    """Where the FIFOs to QEMU go: a local tmpfs (/dev/shm) when there is one, since a FIFO on a network or 9p
    file system (the vcan guest's /tmp is the host's, over 9p) cannot be opened (ENXIO); else the temp dir."""
    shm = "/dev/shm"
    return shm if os.path.isdir(shm) and os.access(shm, os.W_OK | os.X_OK) else None


QEMU_DIR_PREFIX = "shuttle-hil-qemu-"
OWNER = "owner.pid"  # in each QEMU directory: the bench process's pid


def remove_stale_dirs(parent: Path) -> list[Path]:
    """The QEMU directories under `parent` whose bench process is gone (killed with SIGKILL: no `close` ran),
    removed; returns them. A directory without its owner file is another version's or being made: kept."""
    removed = []
    for folder in parent.glob(f"{QEMU_DIR_PREFIX}*"):
        try:
            pid = int((folder / OWNER).read_text())
            os.kill(pid, 0)
        except ProcessLookupError:
            shutil.rmtree(folder, ignore_errors=True)
            removed.append(folder)
        except (OSError, ValueError):
            continue  # no owner file (yet), or a process of another user: not ours to judge
    return removed


class QemuEcu:
    """One QEMU running the firmware, and the two FIFOs to it; `close` stops it and removes its directory. A
    bench killed before `close` leaves its directory; the next QemuEcu removes it (`remove_stale_dirs`), and its
    QEMU, whose CAN port then reads end-of-file, ends itself."""

    def __init__(self, elf: Path, timeout_s: float = PEER_TIMEOUT_S, nv_file: Path | None = None) -> None:
        """`nv_file`: the emulated flash, kept across QEMU's restarts (the firmware's "dtc.nv" links to it)."""
        qemu = tool("qemu-system-arm", QEMU_PACKAGE)
        self.timeout_s = timeout_s
        parent = Path(_fifo_parent() or tempfile.gettempdir())
        remove_stale_dirs(parent)
        self.dir = Path(tempfile.mkdtemp(prefix=QEMU_DIR_PREFIX, dir=parent))
        self._rx = self._tx = -1
        try:
            (self.dir / OWNER).write_text(str(os.getpid()))
            if nv_file is not None:
                (self.dir / "dtc.nv").symlink_to(nv_file.resolve())
            os.mkfifo(self.dir / "to_ecu")
            os.mkfifo(self.dir / "from_ecu")
            self._rx = os.open(self.dir / "from_ecu", os.O_RDONLY | os.O_NONBLOCK)
            self._console = open(self.dir / "console.txt", "wb")
            self.proc = subprocess.Popen(
                [qemu, *QEMU_FLAGS, "-kernel", str(elf)], cwd=self.dir, stdin=subprocess.DEVNULL,
                stdout=self._console, stderr=subprocess.STDOUT, start_new_session=True,
            )  # fmt: skip
            self._tx = self._open_writer(self.dir / "to_ecu")
        except BaseException:
            self.close()
            raise

    def _open_writer(self, path: Path) -> int:
        """The FIFO's write end, once the firmware has opened its read end (ENXIO until then)."""
        deadline = time.monotonic() + START_TIMEOUT_S
        while True:
            try:
                fd = os.open(path, os.O_WRONLY | os.O_NONBLOCK)
                os.set_blocking(fd, True)
                return fd
            except OSError as exc:
                if exc.errno != 6:  # ENXIO: no reader yet
                    raise
            if self.proc.poll() is not None:
                raise FirmwareError(f"QEMU ended before the firmware opened its CAN port: {self.console()}")
            if time.monotonic() > deadline:
                raise FirmwareError(f"the firmware did not open its CAN port within {START_TIMEOUT_S:.0f} s")
            time.sleep(0.005)

    def console(self) -> str:
        """What the firmware and QEMU printed (a fault report), on one line."""
        text = (self.dir / "console.txt").read_text(errors="replace") if (self.dir / "console.txt").exists() else ""
        return " ".join(text.split()) or "(nothing printed)"

    def _lost(self, why: str) -> FirmwareError:
        with contextlib.suppress(subprocess.TimeoutExpired):
            self.proc.wait(1.0)
        code = self.proc.poll()
        said = self.console()
        if (m := re.search(r"HardFault at PC (0x[0-9a-f]{8})", said)) is not None:
            return FirmwareError(f"PIL firmware: HardFault at PC {m.group(1)} (QEMU exit status {code})")
        if code is not None:
            return FirmwareError(f"PIL firmware: QEMU exited with status {code} ({why}): {said}")
        return FirmwareError(f"PIL firmware: {why}")

    def write(self, data: bytes) -> None:
        try:
            os.write(self._tx, data)
        except BrokenPipeError:
            raise self._lost("it closed its CAN port") from None

    def read(self, n: int) -> bytes:
        chunks, left = [], n
        while left > 0:
            ready, _, _ = select.select([self._rx], [], [], self.timeout_s)
            if not ready:
                raise self._lost(f"no answer for {self.timeout_s:.1f} s (the firmware stopped answering)")
            chunk = os.read(self._rx, left)
            if not chunk:
                raise self._lost("it closed its CAN port")
            chunks.append(chunk)
            left -= len(chunk)
        return b"".join(chunks)

    def close(self) -> None:
        proc = getattr(self, "proc", None)
        if proc is not None and proc.poll() is None:
            with contextlib.suppress(OSError):
                os.write(self._tx, REQUEST.pack(COMMANDS["QUIT"], 0, 0) + bytes(ROOM))
            try:
                proc.wait(2.0)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        for fd in (self._rx, self._tx):
            if fd >= 0:
                os.close(fd)
        self._rx = self._tx = -1
        if getattr(self, "_console", None) is not None:
            self._console.close()
        shutil.rmtree(self.dir, ignore_errors=True)


class PilLogic:
    """The VCU node's logic in the firmware (`hil.bench.vcu_node.VcuLogic`'s interface); `counts` holds the
    SysTick counts of every request that stepped, in order."""

    lockstep = True  # set by the node: under the real-time clock a tick is filed, not answered
    # XCP_CMD, DIAG_FUNCTIONAL, DIAG_REQUEST: passed to the firmware at once, its answers in `replies`
    tool_ids = (*transport_ids("XCP")[:1], *transport_ids("ISOTP")[:2])

    def __init__(self, firmware: Firmware, strategy: int, timeout_s: float = PEER_TIMEOUT_S,
                 nv_file: Path | None = None, fd: FdBus | None = None) -> None:  # fmt: skip
        """`fd`: on the CAN FD bus (with SecOC when it has keys)."""
        self.qemu = QemuEcu(firmware.elf, timeout_s, nv_file)
        self.pending: list[bytes] = []
        self.answer: list[can.Message] = []
        self.answered: list[can.Message] = []  # the tool ports' answers to the last tool frame
        self.command_counts: list[int] = []  # the SysTick counts of each XCP command's request
        self.last_systick = 0
        self.counts: list[int] = []
        self.rx_counts: list[int] = []  # of each stepping request's counts, those of its frames' receive path
        self._rx = 0  # receive-path counts of requests filed since the last step
        self.final: dict[str, int] | None = None  # `stats()` as the firmware stood when closed
        try:
            self._exchange("INIT", strategy)
            if fd is not None:
                self._request("BUS", [], fd.ecu_bus, body=fd.key_bytes(SECOC_SENDERS))
        except BaseException:
            self.qemu.close()
            raise

    def __getstate__(self) -> dict:
        raise TypeError("the Cortex-M4 firmware in QEMU has no snapshot (its state is the emulator's)")

    @property
    def steps(self) -> int:
        return len(self.counts)

    def _exchange(self, command: str, argument: int = 0) -> tuple[int, list[can.Message]]:
        """Send what is pending with this command; (the accepted tick or -1, the frames the firmware sent)."""
        pending, self.pending = self.pending, []
        limit = PROTOCOL.max_frames
        while len(pending) > limit:  # a flood: filed in requests of their own first
            self._request("FILE", pending[:limit], 0)
            pending = pending[limit:]
        return self._request(command, pending, argument)

    def _request(self, command: str, frames: list[bytes], argument: int, body: bytes = b"") -> tuple[int, list]:
        """One request: its frames (or, with none, the bytes of `body`) in room for PIL_MAX_FRAMES frames (the
        firmware reads a request in one call)."""
        body = b"".join(frames) or body
        self.qemu.write(REQUEST.pack(COMMANDS[command], len(frames), argument) + body + bytes(ROOM - len(body)))
        count, has_tick, tick, systick, systick_rx = REPLY.unpack(self.qemu.read(REPLY.size))
        self.last_systick = systick
        raw = self.qemu.read(count * FRAME.size) if count else b""
        out = [_decode(raw[i : i + FRAME.size]) for i in range(0, len(raw), FRAME.size)]
        stepped = command == "STEP" or (command == "LOCKSTEP" and has_tick and tick not in (START, END))
        if stepped:
            self.counts.append(systick)
            self.rx_counts.append(self._rx + systick_rx)  # the step's frames' receive path, filed since the last
            self._rx = 0
        else:
            self._rx += systick_rx
        return (tick if has_tick else -1), out

    def receive(self, msg: can.Message) -> int:
        self.pending.append(_encode(msg))
        if msg.arbitration_id in self.tool_ids and not msg.is_extended_id:
            self.answered = self._exchange("FILE")[1]  # a tool between steps: answered at once, as on a vehicle
            self.command_counts.append(self.last_systick)
            return -1
        if msg.arbitration_id != TICK.frame_id or msg.is_extended_id:
            return -1
        tick, self.answer = self._exchange("LOCKSTEP" if self.lockstep else "FILE")
        return tick

    def replies(self) -> list[can.Message]:
        """The firmware's answer to the tool frame `receive` passed on last, once."""
        out, self.answered = self.answered, []
        return out

    def on_tick(self, tick: int) -> list[can.Message]:
        """The answer the firmware gave to the tick `receive` returned."""
        out, self.answer = self.answer, []
        return out

    def step(self) -> list[can.Message]:
        return self._exchange("STEP")[1]

    def stats(self) -> dict[str, int]:
        """The firmware's counts: frames accepted and rejected by reason, steps, stack used and its size (bytes),
        the secured frames checked by verdict."""
        self._request("STATS", [], 0)  # a reply with no frames, then the record
        values = STATS.unpack(self.qemu.read(STATS.size))
        n = len(Rejection)
        return {"accepted": values[0], "rejected": list(values[1 : 1 + n]), "steps": values[1 + n],
                "stack_used_bytes": values[2 + n], "stack_bytes": values[3 + n],
                "secoc": list(values[4 + n :])}  # fmt: skip

    def close(self) -> None:
        try:
            if self.qemu.proc.poll() is None:
                self.final = self.stats()
        except FirmwareError:
            pass  # already reported by the run that lost it
        finally:
            self.qemu.close()


class PilVcu:
    """A firmware VCU whose node logic is the Cortex-M4 build in QEMU (one QEMU per node)."""

    def __init__(self, firmware: Firmware, strategy: int, timeout_s: float = PEER_TIMEOUT_S,
                 nv_file: Path | None = None) -> None:  # fmt: skip
        self.firmware = firmware
        self.strategy = strategy
        self.timeout_s = timeout_s
        self.nv_file = nv_file  # the DTC memory's emulated flash, shared by this VCU's runs
        self.logics: list[PilLogic] = []  # what the runs of this VCU measured

    def node_logic(self, fd: FdBus | None = None) -> PilLogic:
        logic = PilLogic(self.firmware, self.strategy, self.timeout_s, self.nv_file, fd)
        self.logics.append(logic)
        return logic
