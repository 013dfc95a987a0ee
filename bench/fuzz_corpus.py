"""The fuzz harnesses' seed corpus (`python -m bench.fuzz --seed-corpus`): inputs in each harness's format
(tests/fuzz/fuzz_<name>.c) from the bench's own traffic.

- `ecu`, `wire`, `e2e`: the frames the VCU hears in lockstep runs of the Manhattan cycle's first 40 s, fault-free
  and with each fault kind of the campaign injected (hil/faults/inject.py), on the classical bus and on CAN FD
  with SecOC (the senders' keys are the harness's), cut into inputs of a few hundred frames at the cycle's
  drive-offs, stops and faults.
- `xcp`, `isotp`, `secoc`: sessions written here from the standards' command sequences (a calibration tool's
  XCP session, a UDS tester's ISO-TP requests and responses, a sender's frames delivered, repeated and lost).
- `plant_rx`: the frames the plant hears (the VCU's) in the same runs, classical and CAN FD.
- `logs`: the bus log of a short lockstep run in every format `replay` reads (each text one gzipped too), whole
  and cut at 60 % as a killed writer leaves it.
"""

from __future__ import annotations

import hashlib
import struct
from collections.abc import Sequence
from pathlib import Path

import can

from bench.fuzz_records import ecu_record
from dbc import database
from firmware_model.config import VDCLINK
from firmware_model.secoc_port import FdBus
from firmware_model.wire_layout import MESSAGES, SECOC_SENDERS
from hil.bench.bus_config import BusConfig
from hil.bench.clock import TICK
from hil.bench.log_read import SUFFIXES
from hil.bench.run import run_in_process
from hil.faults.campaign import FAULTS
from hil.faults.inject import Fault, FaultyBus, Injector
from plant.cycle import load_shipped
from plant.maps import default_map
from plant.params import DEFAULT

SECONDS = 40.0
FRAMES_PER_INPUT = 400  # ~30 steps: a few kilobytes, within the ecu harness's max_len
VCU_SENDERS = {m.frame_id for m in database().messages if m.senders == ["VCU"]}
BUS_CLASSICAL, BUS_FD_SECOC = 3, 2  # the ecu harness's bus codes (3: no bus set, classical)


def harness_keys() -> dict[str, bytes]:
    """The SecOC keys fuzz_ecu.c gives the ECU: byte k of the key block is k * 7 + 1."""
    block = bytes((k * 7 + 1) & 0xFF for k in range(16 * len(SECOC_SENDERS)))
    return {name: block[16 * i : 16 * (i + 1)] for i, name in enumerate(SECOC_SENDERS)}


def _heard(fault: Fault | None, fd: bool, keys: bool = True) -> tuple[list[can.Message], list[can.Message]]:
    """The frames on the bus the VCU hears and those the plant hears, in order, of one run of the cycle's first
    SECONDS (`fd`: on CAN FD, with SecOC if `keys`)."""
    cycle = load_shipped("manhattan").truncated(SECONDS)
    keys = harness_keys() if fd and keys else None
    fd_bus = FdBus(keys) if fd else None
    injector = Injector([fault] if fault else [], seed=1, fd=fd_bus)
    heard: dict[str, list[can.Message]] = {"vcu": [], "plant": []}

    class Listening(FaultyBus):
        def recv(self, timeout=None):
            msg = self.inner.recv(timeout)
            if msg is not None:
                heard["plant" if self.is_plant else "vcu"].append(msg)
            return msg

    def wrap(bus, node: str):
        return Listening(bus, injector, node)

    from hil.ecu.fixed_controller import build_vcu

    lm = default_map(DEFAULT)
    firmware = build_vcu("fixed", "paper", DEFAULT, lm)
    run_in_process(cycle, "vdclink", firmware.make("vdclink"), "fixed", DEFAULT, lm, wrap=wrap,
                   bus=BusConfig(fd=fd or None), secoc_keys=keys, keep_trace=False)  # fmt: skip
    return ([m for m in heard["vcu"] if m.arbitration_id not in VCU_SENDERS],
            [m for m in heard["plant"] if m.arbitration_id in VCU_SENDERS])  # fmt: skip


def _logs() -> list[bytes]:
    """A 0.2 s lockstep run's bus log in each format the logs harness picks by its first byte, whole and cut."""
    import tempfile

    from hil.ecu.fixed_controller import build_vcu

    lm = default_map(DEFAULT)
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        for index, suffix in enumerate(SUFFIXES):
            path = Path(tmp) / f"seed{suffix}"
            run_in_process(load_shipped("manhattan").truncated(0.2), "vdclink", build_vcu("fixed", "paper", DEFAULT, lm)
                           .make("vdclink"), "fixed", DEFAULT, lm, log_path=path, keep_trace=False)  # fmt: skip
            data = path.read_bytes()
            out += [bytes([index]) + data, bytes([index]) + data[: len(data) * 3 // 5]]
    return out


def _plant_inputs(frames: list[can.Message], config: int) -> list[bytes]:
    """The plant_rx harness's inputs: its configuration byte (bit 0 CAN FD, bit 1 sealed) and FRAMES_PER_INPUT
    frames from the run's start, a third and two thirds in."""
    starts = [0, len(frames) // 3, 2 * len(frames) // 3]
    return [bytes([config]) + b"".join(ecu_record(m) for m in frames[s : s + FRAMES_PER_INPUT]) for s in starts]


def _ecu_inputs(frames: list[can.Message], bus: int, starts: list[int]) -> list[bytes]:
    config = bytes([bus | (VDCLINK << 2)])
    return [config + b"".join(ecu_record(m) for m in frames[s : s + FRAMES_PER_INPUT]) for s in starts]


def _starts(frames: list[can.Message], fault: Fault | None) -> list[int]:
    """Where inputs begin: the run's start, and the step the fault starts (else the cycle's 10th and 25th s)."""
    ticks = [i for i, m in enumerate(frames) if m.arbitration_id == TICK.frame_id]
    steps = [fault.start_step - 10] if fault else [1000, 2500]
    return [0, *(ticks[min(s, len(ticks) - 1)] for s in steps if s > 0)]


def _wire_and_e2e(frames: list[can.Message]) -> tuple[list[bytes], list[bytes]]:
    wire, e2e = {}, {}
    for m in frames:
        wire.setdefault((m.arbitration_id, bytes(m.data[:8])), struct.pack("<H", m.arbitration_id) + bytes(m.data))
    for message in database().messages:
        ours = [bytes(m.data[: message.length]) for m in frames if m.arbitration_id == message.frame_id][:40]
        layout = MESSAGES.get(message.frame_id)
        if ours and layout is not None:
            e2e[message.frame_id] = struct.pack("<HB", layout.data_id, 2) + b"".join(
                bytes([len(d)]) + d for d in ours)  # fmt: skip
    return list(wire.values())[:150], list(e2e.values())


def _xcp() -> list[bytes]:
    """A calibration tool's session (ASAM MCD-1 XCP part 2 command codes), after the harness's login."""
    connect, status, sync = b"\xff\x00", b"\xfd", b"\xfc"
    get_id = b"\xfa\x01", b"\xfa\x05"
    set_mta = b"\xf6\x00\x00\x00" + struct.pack("<I", 0x00020000)
    upload, short = b"\xf5\x08", b"\xf4\x04\x00\x00" + struct.pack("<I", 0x00010000)
    download = b"\xf0\x02\x05\x00"
    pages = b"\xea\x01\x00", b"\xeb\x83\x00\x01", b"\xe4\x00\x00\x00\x01"
    daq = (b"\xd6", b"\xd5\x00\x01\x00", b"\xd4\x00\x00\x00\x02", b"\xd3\x00\x00\x00\x00\x02",
           b"\xe2\x00\x00\x00\x00\x00", b"\xe1\xff\x04\x00" + struct.pack("<I", 0x00010000),
           b"\xe0\x10\x00\x00\x00\x00\x01\x00", b"\xde\x02\x00\x00", b"\xdd\x01")  # fmt: skip
    session = [connect, status, *get_id, set_mta, upload, short, set_mta, download, *pages, *daq, sync]
    body = b"".join(bytes([len(c)]) + c for c in session)
    events = b"\x0f" * 5
    big_download = bytes([len(set_mta)]) + set_mta + b"\x08\xf1\x06" + bytes(6)  # DOWNLOAD_NEXT out of sequence
    return [b"\x01" + body + events, b"\x00" + body, b"\x01" + big_download]


def _isotp() -> list[bytes]:
    """A UDS tester's requests as ISO 15765-2 frames (op 0), a response sent (op 2) and drained (op 3)."""
    single = b"\x00\x08\x03\x22\xf1\x90" + bytes(4)
    first = b"\x00\x08\x10\x0a\x2e\xf1\x90\x01\x02\x03"
    consecutive = b"\x00\x08\x21\x04\x05\x06\x07\xcc\xcc\xcc"
    flow = b"\x00\x08\x30\x00\x00" + bytes(5)
    respond = b"\x02\x28\x00\x41\x03"  # 40 bytes from 0x41, then the frames due
    return [single, first + b"\x03" + consecutive, respond + b"\x03" + flow + b"\x03" + b"\x01" * 3 + b"\x03",
            b"\x80\x08\x02\x3e\x00" + bytes(5) + b"\x01" * 101 + first]


def _secoc() -> list[bytes]:
    """A sender's frames (op 0) delivered in order (1), repeated, changed (2), lost (5), with receiver steps (4)."""
    sends = b"".join(b"\x00" + bytes([k] * 8) for k in range(4))
    deliver = b"\x01\x00\x01\x01\x01\x02\x01\x01"  # the first three, then the second again
    return [sends + deliver, sends + b"\x02\x03\x05\x01" + b"\x05\x20\x04\x04\x00" + bytes(8) + b"\x01\x04",
            sends + b"\x03\x14" + bytes(20)]


def _from_runs() -> dict[str, list[bytes]]:
    """The ecu, wire, e2e and plant_rx seeds: the frames of the cycle's runs, fault-free and with each fault."""
    inputs: dict[str, list[bytes]] = {"ecu": [], "wire": [], "e2e": [], "plant_rx": []}
    faults = [None, *(Fault.timed(k, 12.0, 3.0) for k in FAULTS if k != "bus_off"),
              Fault.timed("bus_off", 12.0, 0.5, target="BMS")]  # fmt: skip
    for fault in faults:
        frames, plant = _heard(fault, fd=False)
        inputs["ecu"] += _ecu_inputs(frames, BUS_CLASSICAL, _starts(frames, fault))
        inputs["plant_rx"] += _plant_inputs(plant, 0) + _plant_inputs(plant, 2)  # as heard, and sealed
        if fault is None:
            inputs["wire"], inputs["e2e"] = _wire_and_e2e(frames)
    frames, _ = _heard(None, fd=True)
    inputs["ecu"] += _ecu_inputs(frames, BUS_FD_SECOC, _starts(frames, None))
    _, plant = _heard(None, fd=True, keys=False)
    inputs["plant_rx"] += _plant_inputs(plant, 1) + _plant_inputs(plant, 3)
    return inputs


WRITTEN = {"xcp": _xcp, "isotp": _isotp, "secoc": _secoc, "logs": _logs}  # seeds that need no run of the cycle
FROM_RUNS = ("ecu", "wire", "e2e", "plant_rx")


def write_corpus(root: Path, harnesses: Sequence[str] | None = None) -> dict[str, int]:
    """The seed inputs of `harnesses` (default every one) into root/<harness>/, replacing what is there (named by
    their SHA-1, as libFuzzer names them); the cycle's runs are made only for the harnesses seeded from them."""
    wanted = [*FROM_RUNS, *WRITTEN] if harnesses is None else list(harnesses)
    inputs = {h: make() for h, make in WRITTEN.items() if h in wanted}
    if set(wanted) & set(FROM_RUNS):
        inputs.update({h: items for h, items in _from_runs().items() if h in wanted})
    for harness, items in inputs.items():
        folder = root / harness
        folder.mkdir(parents=True, exist_ok=True)
        for old in folder.iterdir():
            old.unlink()
        for item in items:
            (folder / hashlib.sha1(item).hexdigest()).write_bytes(item)
    return {h: len(v) for h, v in inputs.items()}
