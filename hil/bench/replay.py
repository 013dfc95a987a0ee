"""Replay a recorded bus log into a fresh VCU and check that it sends the recorded frames, bit for bit.

The plant's frames of the log (DRIVER_DEMAND, BMS, inverters, HIL_TICK) are fed
in their order to the VCU's own node logic (`hil.bench.vcu_node.VcuLogic`); the
frames it answers with are compared with the VCU's frames of the log (the four
commands and VCU_STATUS), in order; HIL_TICK_ACK is the bench's, not the VCU's
output, and its counter depends on the start handshake, so it is left out.  The log must come from a
lockstep run (the ticks say when the VCU stepped).  In a log cut short (no HIL_TICK(END)) the steps the
VCU was lost answering, wholly or in part, are counted as unanswered, not compared; reading a log, torn tails
included: `hil.bench.log_read`.
"""

from __future__ import annotations

from typing import NamedTuple

import can

from firmware_model import secoc
from firmware_model.secoc_port import SECURED_IDS, FdBus
from firmware_model.tx_map import COMMAND_IDS, STATUS_ID
from firmware_model.wire_layout import MESSAGES
from firmware_model.wire_rx import WireReceiver
from hil.bench.clock import END, START
from hil.bench.log_read import ReplayError
from hil.bench.vcu_node import PLANT_IDS, logic_for

OUTPUT_IDS = (*COMMAND_IDS, STATUS_ID)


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
    cut: bool  # the log ends without HIL_TICK(END): the run was stopped or killed before the cycle's end


def _text(fid: int, data: bytes) -> str:
    return f"{fid:03X}#{data.hex().upper()}"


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
    return ReplayReport(ticks, compared, mismatches, abs(len(recorded) - len(replayed)), unanswered, not ended)
