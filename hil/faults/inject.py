"""Fault injection between the nodes: a python-can bus wrapper per node, one schedule in lockstep steps.

Each node's bus is wrapped by a `FaultyBus` that applies the active faults to
the frames the node sends; the frames stay real (the receivers' E2E, length
and range checks judge them).  Time is the lockstep step: the plant's
HIL_TICK(k) passes through the plant's wrapper, frames the plant sends before
it belong to step k, frames the VCU sends after it too.  The bench's own tick
frames are never faulted.  A fault acts on the steps [start, start + steps).

The faults (`KINDS`), each on one message ID, one node or all:
- `loss`: each frame lost with probability `rate`; `loss_burst`: all lost;
- `delay`: a frame held back `delay_steps` with probability `rate`, released
  after the newer frames of its step (so the receiver sees them out of order);
  its effect starts when a held frame is overtaken by a newer one of its ID
  (frames all held in a row arrive late but in order, which E2E cannot see);
- `duplicate`: every frame sent twice;
- `bit_flip`: one random bit of a frame flipped with probability `rate`;
- `stale`: the alive counter frozen at its value when the fault starts, the CRC
  recomputed (a sender whose data stopped updating);
- `wrong_dlc`: frames one byte short;
- `babbling`: a node floods ID 0x000 taking `load` of the bus; the other
  frames keep the bandwidth left in order of priority (lowest ID first) and
  the rest lose arbitration every step (a few of the flood's frames are put on
  the bus, as a log would show them);
- `bus_off`: a node sends nothing for the fault's steps plus its controller's
  recovery (128 x 11 recessive bits, 2.8 ms at 500 kbit/s: one step more);
- `speed_drift`: INV_FL's speed reads high by `value` rpm/s since the start
  (within range, CRC valid: a lying sensor);
- `vdc_high`: BMS_STATUS's pack voltage reads `value` V high (within range);
- `stall`: a node late: in each step of the fault the first frame it sends is held up `value` s (its thread
  sleeps in `send`: an overrun past the 10 ms period, or beyond the peer's timeout a hung node); the frames
  themselves are untouched;
- the attacks of `hil.faults.attacks` (a hostile node's frames; a node with a wrong key).

On the CAN FD bus (`fd`) the faults act on the secured frames as they are on the wire (a flipped bit anywhere in
the 20 bytes; `wrong_dlc` the next shorter CAN FD length), and those of a sender (`stale`, `speed_drift`,
`vdc_high`) on its classical bytes, which the sender then authenticates as ever (the bench holds its key).
"""

from __future__ import annotations

import math
import random
import time
from dataclasses import dataclass
from typing import Any

import can

from dbc import BITRATE, DATA_BITRATE
from dbc.busload import fd_worst_case_frame_bits, worst_case_frame_bits
from dbc.scaling import UNIT, Scales
from firmware_model import secoc
from firmware_model.cint import sat
from firmware_model.config import TICK_MS
from firmware_model.secoc_port import SECURED_IDS, FdBus
from firmware_model.wire_codec import CODECS
from firmware_model.wire_layout import BMS_STATUS, INV_FL_STATUS, MESSAGES
from firmware_model.wire_layout import BY_NAME as MESSAGES_BY_NAME
from hil.bench.clock import START, TICK, TICK_ACK
from hil.bench.frames import scale
from hil.faults.attacks import ATTACKS, Attacker, wrong_key_frame

KINDS = (
    *ATTACKS,
    "loss",
    "loss_burst",
    "delay",
    "duplicate",
    "bit_flip",
    "stale",
    "wrong_dlc",
    "babbling",
    "bus_off",
    "speed_drift",
    "vdc_high",
    "stall",
)
BENCH_IDS = (TICK.frame_id, TICK_ACK.frame_id)
STEP_S = TICK_MS * 1e-3
# a CAN controller leaves bus-off after 128 occurrences of 11 recessive bits (2.8 ms at 500 kbit/s): a step
BUS_OFF_RECOVERY_STEPS = math.ceil(128 * 11 / BITRATE / STEP_S)
BABBLE_ID = 0x000
BABBLE_FRAMES_PER_STEP = 4  # of the flood, put on the bus each step (the rest is its bus load)
FLOODS = ("babbling", "flood")  # a node that floods, and an attacker that does
STALL_MAX_S = 3600.0


@dataclass(frozen=True)
class Fault:
    kind: str
    start_step: int
    steps: int
    target: str = "all"  # a message name, a node name (a DBC sender), or "all"
    rate: float = 1.0
    delay_steps: int = 2
    load: float = 0.9  # babbling: the share of the bus the flood takes
    value: float = 0.0  # speed_drift: rpm/s; vdc_high: V; stall: s

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"unknown fault '{self.kind}' (choose from {', '.join(KINDS)})")
        if self.steps <= 0 or self.start_step < 0:
            raise ValueError(f"fault {self.kind}: start {self.start_step} and {self.steps} steps must be >= 0 and > 0")
        if not 0.0 <= self.rate <= 1.0 or not 0.0 <= self.load <= 1.0:
            raise ValueError(f"fault {self.kind}: rate and load are shares within 0..1")
        nodes = {m.sender for m in MESSAGES.values() if m.frame_id not in BENCH_IDS}
        names = {m.name for m in MESSAGES.values()} | nodes | {"all"}
        if self.target not in names:
            raise ValueError(f"fault {self.kind}: unknown target '{self.target}' (a message, a node or 'all')")
        if self.kind == "stall" and not 0.0 < self.value <= STALL_MAX_S:
            raise ValueError(f"fault stall: value (the s a step is held up) must be within 0..{STALL_MAX_S:g}, "
                             f"got {self.value}")  # fmt: skip
        if self.kind in ("bus_off", "wrong_key", "stall") and self.target not in nodes:
            known = ", ".join(sorted(nodes))
            raise ValueError(f"fault {self.kind}: the target is a node ({known}), not '{self.target}'")

    @classmethod
    def timed(cls, kind: str, start_s: float, duration_s: float, target: str = "all", **options: Any) -> Fault:
        """A fault timed in seconds of the cycle (10 ms steps; at least one)."""
        return cls(kind, round(start_s / STEP_S), max(1, round(duration_s / STEP_S)), target, **options)

    @property
    def end_step(self) -> int:
        """The first step without the fault (bus-off: after the controller's recovery)."""
        return self.start_step + self.steps + (BUS_OFF_RECOVERY_STEPS if self.kind == "bus_off" else 0)

    def acts_at(self, step: int) -> bool:
        return self.start_step <= step < self.end_step

    def hits(self, frame_id: int) -> bool:
        layout = MESSAGES.get(frame_id)
        if frame_id in BENCH_IDS or layout is None:
            return False
        if self.kind == "wrong_key":  # the inverter's frames, and the VCU's commands to it
            return layout.sender == self.target or layout.name == f"VCU_TRQ_CMD_{self.target.removeprefix('INV_')}"
        return self.target in ("all", layout.name, layout.sender)


def _arbitration_winners(load: float, fd: bool) -> frozenset[int]:
    """The periodic IDs that still fit each 10 ms beside a flood taking `load` of the bus, by priority (on the FD
    bus, the secured messages' frames as long as their two bit rates make them)."""
    budget_s = (1.0 - load) * STEP_S
    winners = []
    for fid in sorted(MESSAGES):
        layout = MESSAGES[fid]
        if fid in BENCH_IDS:
            continue
        if fd and fid in SECURED_IDS:
            nominal, data = fd_worst_case_frame_bits(secoc.FRAME_BYTES)
            frame_s = nominal / BITRATE + data / DATA_BITRATE
        else:
            frame_s = worst_case_frame_bits(layout.dlc) / BITRATE
        per_step_s = frame_s * STEP_S * 1e3 / layout.cycle_ms
        if per_step_s > budget_s:
            break
        budget_s -= per_step_s
        winners.append(fid)
    return frozenset(winners)


@dataclass
class Held:
    """A delayed frame: when it goes out, and whether a newer frame of its ID went out before it."""

    release_step: int
    msg: can.Message
    fault: int  # the index of the fault that holds it
    overtaken: bool = False


class Injector:
    """The fault schedule and its random source, shared by the wrappers of both nodes."""

    def __init__(
        self, faults: list[Fault], seed: int, first_step: int = 0, scales: Scales = UNIT, fd: FdBus | None = None
    ) -> None:
        """`first_step`: the step the run starts with (a run restored from a snapshot, `hil.bench.snapshot`);
        `scales`: the vehicle's wire (a fault's rpm and volts in its counts); `fd`: the CAN FD bus (with the
        senders' keys: a faulty sender still authenticates what it sends)."""
        self.faults = faults
        self.rng = random.Random(seed)
        self.tick = first_step - 1  # the last HIL_TICK the plant sent (before the first: one step before it)
        self.held: list[Held] = []  # delayed frames, in the order they were held
        self.frozen: dict[tuple[int, int], int] = {}  # (fault, frame ID) -> the counter it froze at
        self.first_effect: dict[int, int] = {}  # fault index -> the first step at which it changed a frame
        self._winners = {f.load: _arbitration_winners(f.load, fd is not None) for f in faults if f.kind in FLOODS}
        self.attacker = Attacker(self.rng)
        self._attacked = -1  # the last step the attacker sent in
        self._stalled: dict[int, int] = {}  # stall fault index -> the last step it held its node up in
        self.freshness: dict[int, int] = {}  # each secured message's full freshness value, rebuilt as sent
        keys = fd.keys if fd is not None else None
        self._signers = {fid: secoc.Sender(keys[MESSAGES[fid].sender], MESSAGES[fid].secoc_data_id)
                         for fid in SECURED_IDS} if keys is not None else {}  # fmt: skip
        self._raw_per_rpm = 1.0 / scale(INV_FL_STATUS, "Inv_MotorSpeed", scales)
        self._raw_per_v = 1.0 / scale(BMS_STATUS, "Bms_PackVoltage", scales)

    def active(self, step: int) -> list[Fault]:
        return [f for f in self.faults if f.acts_at(step)]

    def stall_s(self, msg: can.Message, step: int) -> float:
        """How long the node sending `msg` at `step` is held up before it goes out: a stall's `value` at the
        node's first frame of each step of the fault, else 0."""
        held_s = 0.0
        for index, fault in enumerate(self.faults):
            if fault.kind == "stall" and fault.acts_at(step) and fault.hits(msg.arbitration_id):
                if self._stalled.get(index, -1) < step:
                    self._stalled[index] = step
                    self.first_effect.setdefault(index, step)
                    held_s += fault.value
        return held_s

    def stalled_to(self, step: int) -> None:
        """A clock that ran on while the node slept (`shuttle-faulty`'s steps are wall-clock ones): the steps
        the sleep took are the stalled step's, not new ones to be held up in."""
        for index in self._stalled:
            self._stalled[index] = max(self._stalled[index], step)

    def outgoing(self, msg: can.Message, step: int) -> list[can.Message]:
        """What goes on the bus for one frame a node sends at `step`."""
        self._track(msg)
        self.attacker.hear(msg)
        out = [msg]
        for index, fault in enumerate(self.faults):
            if not (fault.acts_at(step) and fault.hits(msg.arbitration_id)):
                continue
            before = out
            out = [m for frame in before for m in self._apply(index, fault, frame, step)]
            if fault.kind != "delay" and _changed(before, out):  # a delay's effect: when one is overtaken
                self.first_effect.setdefault(index, step)
        for held in self.held:  # what goes out now goes out before the older frames of its ID held back
            held.overtaken = held.overtaken or any(m.arbitration_id == held.msg.arbitration_id for m in out)
        return out

    def _track(self, msg: can.Message) -> None:
        """A secured frame's full freshness value, rebuilt from the bits it carries (every frame passes here)."""
        fid = msg.arbitration_id
        if fid in SECURED_IDS and msg.is_fd and len(msg.data) == secoc.FRAME_BYTES:
            last = self.freshness.get(fid, 0)
            self.freshness[fid] = last + (secoc.carried(bytes(msg.data)) - last) % secoc.CARRIED

    def _apply(self, index: int, fault: Fault, msg: can.Message, step: int) -> list[can.Message]:
        kind, rng = fault.kind, self.rng
        if kind == "loss":
            return [] if rng.random() < fault.rate else [msg]
        if kind in ("loss_burst", "bus_off"):
            return []
        if kind in FLOODS:
            return [msg] if msg.arbitration_id in self._winners[fault.load] else []
        if kind == "wrong_key":
            return [wrong_key_frame(msg, self.freshness.get(msg.arbitration_id, 0)) if self._signers else msg]
        if kind in ATTACKS or kind == "stall":  # a hostile node's frames (`attack`); a late node's (`stall_s`)
            return [msg]
        if kind == "delay":
            if rng.random() < fault.rate:
                self.held.append(Held(step + fault.delay_steps, msg, index))
                return []
            return [msg]
        if kind == "duplicate":
            return [msg, _copy(msg, msg.data)]
        if kind == "bit_flip":
            if rng.random() >= fault.rate:
                return [msg]
            data = bytearray(msg.data)
            bit = rng.randrange(8 * len(data))
            data[bit // 8] ^= 1 << (bit % 8)
            return [_copy(msg, data)]
        if kind == "wrong_dlc":  # one byte short; on the FD bus the next shorter FD length
            return [_copy(msg, msg.data[: _shorter(len(msg.data)) if msg.is_fd else len(msg.data) - 1])]
        return [self._rewrite(index, fault, msg, step)]

    def _rewrite(self, index: int, fault: Fault, msg: can.Message, step: int) -> can.Message:
        """A sender whose frame is well formed but wrong: stale (frozen counter) or a lying sensor."""
        codec, fid = CODECS[msg.arbitration_id], msg.arbitration_id
        secured = msg.is_fd and len(msg.data) == secoc.FRAME_BYTES
        raw = codec.unpack(bytes(msg.data)[: MESSAGES[fid].dlc] if secured else bytes(msg.data))
        if raw is None:
            return msg
        counter, payload = raw[1], raw[2:]
        if fault.kind == "stale":
            counter = self.frozen.setdefault((index, msg.arbitration_id), counter)
        elif fault.kind == "speed_drift" and msg.arbitration_id == INV_FL_STATUS.frame_id:
            drift_rpm = fault.value * (step - fault.start_step) * STEP_S
            payload[2] = _within(INV_FL_STATUS, 4, payload[2] + round(drift_rpm * self._raw_per_rpm))
        elif fault.kind == "vdc_high" and msg.arbitration_id == BMS_STATUS.frame_id:
            payload[4] = _within(BMS_STATUS, 6, payload[4] + round(fault.value * self._raw_per_v))
        pdu = bytes(codec.pack(counter, *payload))
        if not secured:
            return _copy(msg, pdu)
        signer = self._signers.get(fid)  # the sender authenticates its wrong data; without SecOC, zero fields
        data = signer.frame_at(pdu, self.freshness[fid]) if signer else secoc.unauthenticated(pdu)
        return _copy(msg, data)

    def release(self, step: int, vcu: bool) -> list[can.Message]:
        """The VCU's (or the plant's) delayed frames due by `step`, in the order they were held."""
        due: list[can.Message] = []
        keep: list[Held] = []
        for held in self.held:
            if held.release_step <= step and (MESSAGES[held.msg.arbitration_id].sender == "VCU") == vcu:
                due.append(held.msg)
                if held.overtaken:  # it arrives after a newer frame of its ID: out of order
                    self.first_effect.setdefault(held.fault, step)
            else:
                keep.append(held)
        self.held = keep
        return due

    def attack(self, step: int) -> list[can.Message]:
        """The hostile node's frames of this step (`hil.faults.attacks`), once a step however often asked."""
        if step == self._attacked:
            return []
        self._attacked = step
        out = []
        for fault in self.active(step):
            if fault.kind in ATTACKS:
                target = MESSAGES_BY_NAME.get(fault.target)
                frames = self.attacker.frames(fault.kind, target.frame_id if target else -1)
                if frames:
                    self.first_effect.setdefault(self.faults.index(fault), step)
                out += frames
        return out

    def flood(self, step: int) -> list[can.Message]:
        """The babbling node's frames of this step that the log shows."""
        if not any(f.kind in FLOODS for f in self.active(step)):
            return []
        return [
            can.Message(arbitration_id=BABBLE_ID, is_extended_id=False, data=self.rng.randbytes(8))
            for _ in range(BABBLE_FRAMES_PER_STEP)
        ]


def _changed(before: list[can.Message], after: list[can.Message]) -> bool:
    return len(before) != len(after) or any(a.data != b.data for a, b in zip(before, after, strict=True))


def _copy(msg: can.Message, data: bytes | bytearray) -> can.Message:
    return can.Message(timestamp=msg.timestamp, arbitration_id=msg.arbitration_id, is_extended_id=False, data=data,
                       is_fd=msg.is_fd, bitrate_switch=msg.bitrate_switch)  # fmt: skip


def _shorter(n: int) -> int:
    """The next CAN FD length below n bytes."""
    return max(length for length in secoc.FD_LENGTHS if length < n)


def _within(layout, signal_index: int, raw: int) -> int:
    """A lie the receiver's range check lets through: held within the signal's DBC range."""
    s = layout.signals[signal_index]
    return sat(raw, s.raw_min, s.raw_max)


class FaultyBus:
    """A node's bus with the injector on its transmit side; everything else is the wrapped bus's.

    `node` is "plant" (its HIL_TICK frames advance the schedule) or "vcu".
    """

    def __init__(self, inner: can.BusABC, injector: Injector, node: str) -> None:
        self.inner = inner
        self.injector = injector
        self.is_plant = node == "plant"

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        """A node's frame out through the faults; before its bench tick frame (the last of its step), the
        node's delayed frames that are due and, from the plant's side, the babbling node's."""
        inj, inner = self.injector, self.inner
        if msg.arbitration_id == TICK.frame_id and self.is_plant:
            tick = CODECS[TICK.frame_id].unpack(bytes(msg.data))
            step = inj.tick + 1
            for frame in [*inj.release(step, vcu=False), *inj.flood(step), *inj.attack(step)]:
                inner.send(frame, timeout)
            if tick is not None and tick[2] < START:  # START and END leave the step as it is
                inj.tick = tick[2]
            inner.send(msg, timeout)
            return
        if msg.arbitration_id == TICK_ACK.frame_id and not self.is_plant:
            for frame in inj.release(inj.tick, vcu=True):
                inner.send(frame, timeout)
            inner.send(msg, timeout)
            return
        step = inj.tick + 1 if self.is_plant else inj.tick
        if held_s := inj.stall_s(msg, step):
            time.sleep(held_s)
        for frame in inj.outgoing(msg, step):
            inner.send(frame, timeout)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)
