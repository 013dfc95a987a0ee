"""The host C ECU as a node on a virtual bus channel, in lockstep with no plant (its inputs stale, as at
power-up), for the tests of its tool ports (XCP, UDS): `step()` sends HIL_TICK and waits for its
acknowledgement; `run()` has a thread step every 10 ms until `pause()`, as a tester meets a running ECU."""

from __future__ import annotations

import ctypes
import threading
import time
from pathlib import Path

import can

from firmware_model.config import VDCLINK
from hil.bench.clock import END, START, TICK
from hil.bench.frames import Transmitter
from hil.bench.vcu_node import VcuNode
from hil.ecu.host_c import CEcuLogic

ACK_ID = 0x7F1  # HIL_TICK_ACK


class Ecu:
    """`ecu`: the host C library's path (a CEcuLogic of it is made), or a node logic (the PIL's)."""

    def __init__(self, ecu, channel: str, nv_file: Path | None = None, strategy: int = VDCLINK) -> None:
        self.logic = CEcuLogic(ctypes.CDLL(str(ecu)), strategy, nv_file) if isinstance(ecu, Path) else ecu
        self.node = VcuNode(can.Bus(interface="virtual", channel=channel), None, peer_timeout_s=120.0,
                            logic=self.logic)  # fmt: skip
        self.bus = can.Bus(interface="virtual", channel=channel, receive_own_messages=False)
        self.bus.set_filters([{"can_id": ACK_ID, "can_mask": 0x7FF}])
        self.tick = Transmitter(TICK)
        self.thread = threading.Thread(target=self.node.run_lockstep, daemon=True)
        self.thread.start()
        self.k = 0
        self._lock = threading.Lock()
        self._clock: threading.Thread | None = None
        self._running = False
        self._send(START)

    def _send(self, value: int) -> None:
        self.bus.send(self.tick.frame([value]))
        while (msg := self.bus.recv(5.0)) is not None:
            if msg.arbitration_id == ACK_ID:
                return
        raise AssertionError("no HIL_TICK_ACK")

    def step(self, n: int = 1) -> None:
        with self._lock:
            for _ in range(n):
                self._send(self.k)
                self.k += 1

    def run(self) -> None:
        """Step every 10 ms in a thread (until `pause`)."""
        self._running = True

        def clock() -> None:
            while self._running:
                self.step()
                time.sleep(0.01)

        self._clock = threading.Thread(target=clock, daemon=True)
        self._clock.start()

    def pause(self) -> None:
        self._running = False
        if self._clock is not None:
            self._clock.join(5.0)
            self._clock = None

    def close(self) -> None:
        self.pause()
        self.bus.send(self.tick.frame([END]))
        self.thread.join(10.0)
        self.node.bus.shutdown()
        self.bus.shutdown()
        self.logic.close()
