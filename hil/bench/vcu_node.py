"""The VCU as a bus node: frames in through the firmware's receive path, a step per tick, frames out.

The VCU is the Python firmware model, anything with `step(Inputs) -> Outputs`
(and `present`, the wheels with a motor, when not all four) whose frames
`VcuLogic` handles in Python, or a firmware that brings its own frame handling
through `node_logic()` (the C application, `hil.ecu.host_c`; the Cortex-M4
firmware in QEMU, `hil.ecu.pil`).  Under the lockstep clock it steps
on HIL_TICK and answers HIL_TICK_ACK after its commands; under the real-time
clock it steps every 10 ms of the monotonic clock on whatever has arrived.
"""

from __future__ import annotations

import time

import can

from firmware_model.dtc import DtcMemory
from firmware_model.rx_map import INVERTER_IDS, Mailbox
from firmware_model.secoc_port import SECURED_IDS, FdBus
from firmware_model.tx_map import COMMAND_IDS, STATUS_ID, command_payload, status_payload
from firmware_model.wire_layout import BMS_LIMITS, BMS_STATUS, DRIVER_DEMAND, MESSAGES
from firmware_model.wire_rx import WireReceiver
from hil.bench.clock import END, PEER_TIMEOUT_S, START, TICK, TICK_ACK, PeerLostError, Periodic
from hil.bench.frames import Transmitter, accept_only, frame
from hil.bench.signals import check

PLANT_IDS = (DRIVER_DEMAND.frame_id, BMS_STATUS.frame_id, BMS_LIMITS.frame_id, *INVERTER_IDS, TICK.frame_id)


class VcuLogic:
    """The VCU node without its bus: frames in, the frames to send out (also what `replay` drives)."""

    lockstep = True  # the node's clock; a logic that answers HIL_TICK itself (the PIL's) reads it

    def __init__(self, vcu, fd: FdBus | None = None) -> None:
        """`fd`: on the CAN FD bus (with SecOC when it has keys), else classical CAN."""
        self.vcu = vcu
        self.present = getattr(vcu, "present", (True,) * len(COMMAND_IDS))
        self.fd = fd.port({"VCU"}) if fd is not None else None
        self.mailbox = Mailbox(WireReceiver(fd=self.fd))
        self.commands = [Transmitter(MESSAGES[fid]) for fid in COMMAND_IDS]
        self.status = Transmitter(MESSAGES[STATUS_ID])
        self.ack = Transmitter(TICK_ACK)
        self.dtc = DtcMemory()  # the ECU's DTC memory (dtc.c's twin), fed by each step's fault word
        self.steps = 0

    def step(self) -> list[can.Message]:
        """One 10 ms step on what has arrived: the four commands and VCU_STATUS."""
        inp = self.mailbox.take()
        out = self.vcu.step(inp)
        self.dtc.step(out.fault_flags, self.dtc.conditions(inp, out))
        self.mailbox.clear()
        frames = [tx.frame(command_payload(out, w, self.present[w])) for w, tx in enumerate(self.commands)]
        frames.append(self.status.frame(status_payload(out)))
        self.steps += 1
        if self.fd is None:
            return frames
        self.fd.step()
        return [frame(f.arbitration_id, self.fd.protect(f.arbitration_id, f.data), fd=True, brs=True)
                if f.arbitration_id in SECURED_IDS else f for f in frames]  # fmt: skip

    def receive(self, msg: can.Message) -> int:
        """One frame into the mailbox; the tick number if it was HIL_TICK, else -1."""
        got = self.mailbox.frame(msg.arbitration_id, msg.data, msg.is_extended_id)
        return got[1][2] if got is not None and got[0].frame_id == TICK.frame_id else -1

    def on_tick(self, tick: int) -> list[can.Message]:
        """Lockstep: the answer to HIL_TICK(tick) (END: nothing)."""
        if tick == START:
            return [self.ack.frame([START])]
        if tick == END or tick < 0:
            return []
        return [*self.step(), self.ack.frame([tick])]

    def dtc_image(self) -> bytes:
        """The DTC memory's non-volatile image (`firmware_model.dtc`)."""
        return self.dtc.nv_bytes()

    def close(self) -> None:
        """Nothing to release (a logic with a process behind it stops it here)."""


def logic_for(vcu, fd: FdBus | None = None) -> VcuLogic:
    """The node logic of a firmware VCU: its own (`node_logic(fd)`), else the Python frame handling around it."""
    make = getattr(vcu, "node_logic", None)
    return make(fd) if make is not None else VcuLogic(vcu, fd)


class VcuNode:
    """`vcu` on the bus through its logic (`logic_for`), or a logic given as it is (restored from a snapshot)."""

    def __init__(self, bus: can.BusABC, vcu, peer_timeout_s: float = PEER_TIMEOUT_S, logic=None,
                 fd: FdBus | None = None) -> None:  # fmt: skip
        self.bus = bus
        self.logic = logic if logic is not None else logic_for(vcu, fd)
        # the plant's messages and the lockstep tick; a logic with an XCP slave (the C's) its commands too
        self.tool_ids = tuple(getattr(self.logic, "tool_ids", ()))
        self.hears = accept_only(bus, (*PLANT_IDS, *self.tool_ids))
        self.peer_timeout_s = peer_timeout_s
        self.foreign = 0  # frames of IDs the node does not hear that reached it (socketcan: 0, filtered in the kernel)
        self.misses = 0  # real time: the 10 ms deadlines the node was past (`Periodic.wait`)

    @property
    def steps(self) -> int:
        return self.logic.steps

    def _receive(self, timeout_s: float) -> int | None:
        """One frame; None if none came, else the tick number of HIL_TICK or -1 (also for a frame not heard)."""
        msg = self.bus.recv(timeout_s)
        if msg is None:
            return None
        if msg.arbitration_id in self.hears and not msg.is_extended_id:
            tick = self.logic.receive(msg)
            if msg.arbitration_id in self.tool_ids:
                self._send(self.logic.replies())  # XCP answers at once, between steps
            return tick
        self.foreign += 1
        return -1

    def _send(self, frames: list[can.Message]) -> None:
        for msg in frames:
            self.bus.send(msg)

    def poll(self) -> bool:
        """Lockstep in one thread: answer the frames waiting on the bus up to a HIL_TICK, without blocking;
        False after END."""
        while (tick := self._receive(0.0)) is not None:
            if tick == END:
                return False
            if tick != -1:
                self._send(self.logic.on_tick(tick))
                return True
        return True

    def close(self) -> None:
        self.logic.close()

    def step_now(self) -> bool:
        """Real time in one thread: file what has arrived, take one step, send its frames; False after END."""
        self.logic.lockstep = False
        while (tick := self._receive(0.0)) is not None:
            if tick == END:
                return False
        self._send(self.logic.step())
        return True

    def run_lockstep(self) -> None:
        while True:
            tick = self._receive(self.peer_timeout_s)
            if tick is None:
                raise PeerLostError(f"VCU node: no frame from the plant for {self.peer_timeout_s:.1f} s")
            if tick == END:
                return
            if tick != -1:
                self._send(self.logic.on_tick(tick))
                check()  # a SIGTERM whose exception an extension lost ends the node here

    def run_realtime(self, period_s: float = 0.01, start: float | None = None) -> None:
        self.logic.lockstep = False
        clock = Periodic(period_s, start)
        heard = time.monotonic()
        while True:
            deadline = clock.next_deadline()
            while True:  # to the deadline; a late node still takes what is waiting (else it never hears)
                remaining = deadline - time.monotonic()
                tick = self._receive(max(remaining, 0.0))
                if tick == END:
                    return
                if tick is not None:
                    heard = time.monotonic()
                elif remaining <= 0.0:
                    break
            if time.monotonic() - heard > self.peer_timeout_s:
                raise PeerLostError(f"VCU node: no frame from the plant for {self.peer_timeout_s:.1f} s")
            self._send(self.logic.step())
            check()
            clock.wait()
            self.misses = clock.misses
