"""Replay a recorded bus log into a fresh VCU and check that it sends the recorded frames, bit for bit.

The plant's frames of the log (DRIVER_DEMAND, BMS, inverters, HIL_TICK) are fed
in their order to the VCU's own node logic (`hil.bench.vcu_node.VcuLogic`); the
frames it answers with are compared with the VCU's frames of the log (the four
commands and VCU_STATUS), in order; HIL_TICK_ACK is the bench's, not the VCU's
output, and its counter depends on the start handshake, so it is left out.  The log must come from a
lockstep run (the ticks say when the VCU stepped).  In a log cut short (no HIL_TICK(END)) the steps the
VCU was lost answering, wholly or in part, are counted as unanswered, not compared.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import NamedTuple

import can
from can.io.player import MESSAGE_READERS

from firmware_model import secoc
from firmware_model.secoc_port import SECURED_IDS, FdBus
from firmware_model.tx_map import COMMAND_IDS, STATUS_ID
from firmware_model.wire_layout import MESSAGES
from firmware_model.wire_rx import WireReceiver
from hil.bench.buslog import log_suffix
from hil.bench.clock import END, START
from hil.bench.vcu_node import PLANT_IDS, logic_for

OUTPUT_IDS = (*COMMAND_IDS, STATUS_ID)


class ReplayError(ValueError):
    """The log cannot be read or holds no lockstep run."""


class Mismatch(NamedTuple):
    index: int  # of the VCU frame, counted from the first
    step: int  # the lockstep tick it answered
    recorded: str  # "ID#DATA"
    replayed: str


class ReplayReport(NamedTuple):
    steps: int
    frames_compared: int
    mismatches: list[Mismatch]
    missing: int  # recorded frames the replay did not produce, or the reverse (> 0: lengths differ)
    unanswered: int  # steps at the end of a cut log that the recorded VCU did not (fully) answer: it was lost


def _text(fid: int, data: bytes) -> str:
    return f"{fid:03X}#{data.hex().upper()}"


READ_FORMATS = tuple(sorted(MESSAGE_READERS))
CANDUMP_LINE = re.compile(r"\(\d+(\.\d+)?\)\s+\S+\s+[0-9A-Fa-f]{1,8}#(R\d?|[0-9A-Fa-f]*)(\s+[RT])?")


def read_log(path: Path) -> list[can.Message]:
    """The frames of a bus log, by its suffix; a file that is not one is a one-line ReplayError."""
    if not path.exists():
        raise ReplayError(f"{path}: no such file")
    if not path.is_file():
        raise ReplayError(f"{path}: not a file")
    suffix = log_suffix(path)
    if suffix not in READ_FORMATS:
        formats = ", ".join(READ_FORMATS)
        raise ReplayError(f"{path}: the suffix must be one of {formats} (python-can's readers), optionally .gz")
    if path.suffix.lower() == ".log":
        _check_candump_lines(path)
    try:
        frames = list(can.LogReader(str(path)))
    except Exception as exc:  # a third-party parser on untrusted bytes: anything it raises means a damaged file
        raise ReplayError(f"{path}: cannot read the log: {type(exc).__name__}: {exc}") from None
    if not frames:
        raise ReplayError(f"{path}: holds no frames in the format its suffix names ({suffix})")
    lengths = {fid: layout.dlc for fid, layout in MESSAGES.items()}
    for i, msg in enumerate(frames, start=1):
        fd = msg.is_fd and msg.arbitration_id in SECURED_IDS  # the CAN FD bus's frame of it (`dbc.fd`)
        want = secoc.FRAME_BYTES if fd else lengths.get(msg.arbitration_id)
        if want is not None and not msg.is_extended_id and len(msg.data) != want:
            raise ReplayError(
                f"{path}: a damaged log: frame {i} (ID 0x{msg.arbitration_id:03X}) has {len(msg.data)} bytes, "
                f"the {'FD ' if fd else ''}DBC's is {want}"
            )
    return frames


def _check_candump_lines(path: Path) -> None:
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ReplayError(f"{path}: cannot read the log: {exc}") from None
    for line_no, line in enumerate(text.splitlines(), start=1):
        if line.strip() and not CANDUMP_LINE.fullmatch(line.strip()):
            raise ReplayError(f"{path}:{line_no}: not a candump log line: '{line.strip()[:60]}'")


def recorded_strategy(frames: list[can.Message]) -> int | None:
    """Vcu_Strategy of the first valid VCU_STATUS in the log (on the FD bus, its classical bytes)."""
    rx = WireReceiver()
    for msg in frames:
        if msg.arbitration_id == STATUS_ID:
            data = bytes(msg.data)[: MESSAGES[STATUS_ID].dlc] if msg.is_fd else bytes(msg.data)
            got = rx.receive(msg.arbitration_id, data, msg.is_extended_id)
            if got is not None:
                return got[1][3]
    return None


def recorded_bus(frames: list[can.Message]) -> tuple[bool, bool]:
    """(the log is of the CAN FD bus, its secured frames carry SecOC authenticators)."""
    secured = [m for m in frames if m.arbitration_id in SECURED_IDS and m.is_fd]
    mac = slice(secoc.MAC_OFFSET, secoc.MAC_OFFSET + secoc.MAC_BYTES)
    return bool(secured), any(any(bytes(m.data)[mac]) for m in secured)


def replay(frames: list[can.Message], vcu, limit: int = 20, fd: FdBus | None = None) -> ReplayReport:
    """`fd`: the CAN FD bus the log was recorded on (`recorded_bus`), with the keys it was authenticated with."""
    logic = logic_for(vcu, fd)
    try:
        return _replay(frames, logic, limit)
    finally:
        logic.close()


def _replay(frames: list[can.Message], logic, limit: int) -> ReplayReport:
    recorded: list[tuple[int, bytes]] = []
    replayed: list[tuple[int, int, bytes]] = []  # tick, id, data
    ticks, ended = 0, False
    for msg in frames:
        fid = msg.arbitration_id
        if fid in PLANT_IDS:
            tick = logic.receive(msg)
            ended = ended or tick == END
            if tick >= 0 and tick != START:
                answer = logic.on_tick(tick)
                ticks += bool(answer)
                replayed += [(tick, f.arbitration_id, bytes(f.data)) for f in answer if f.arbitration_id in OUTPUT_IDS]
        elif fid in OUTPUT_IDS:
            recorded.append((fid, bytes(msg.data)))
    unanswered = 0
    if not ended and len(replayed) > len(recorded):  # a run cut short: the VCU was lost answering its last steps
        cut = {tick for tick, _, _ in replayed[len(recorded) :]}
        unanswered, ticks, replayed = len(cut), ticks - len(cut), replayed[: len(recorded)]
    if ticks == 0:
        raise ReplayError("the log holds no lockstep step (no HIL_TICK): record it with --clock lockstep")
    mismatches = []
    for i, ((fid, data), (tick, r_fid, r_data)) in enumerate(zip(recorded, replayed, strict=False)):
        if (fid, data) != (r_fid, r_data) and len(mismatches) < limit:
            mismatches.append(Mismatch(i, tick, _text(fid, data), _text(r_fid, r_data)))
    compared = min(len(recorded), len(replayed))
    return ReplayReport(ticks, compared, mismatches, abs(len(recorded) - len(replayed)), unanswered)
