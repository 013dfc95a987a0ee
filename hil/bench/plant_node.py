"""The plant as bus nodes: `plant.simulate.plant_loop` (the same physics as the offline loop) stepped by a clock.

Each step the node's port (`hil.bench.plant_port`) sends the plant's frames and
files the VCU's; the clock decides when the step ends.  Lockstep: after the
start handshake, HIL_TICK(k) follows the step's frames and the step ends on
HIL_TICK_ACK(k).  Real time: the step ends at the next 10 ms deadline.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import can

from firmware_model.config import TICK_MS
from firmware_model.secoc_port import FdBus
from firmware_model.tx_map import COMMAND_IDS
from hil.bench.buslog import FrameSink
from hil.bench.clock import END, HELLO_EVERY_S, PEER_TIMEOUT_S, START, VCU_PHASE_S, PeerLostError, Periodic
from hil.bench.live import EVERY_S, LiveState
from hil.bench.plant_port import PlantPort
from hil.bench.signals import check
from plant import wire_fit
from plant.cycle import Cycle
from plant.maps import LossMap
from plant.params import Params
from plant.simulate import PlantOutcome, PlantState, load_kernels, plant_loop


class PlantNode:
    """The plant's nodes stepped by a clock (`run_lockstep`, `run_realtime`); `port` has their frames and timing."""

    def __init__(
        self,
        bus: can.BusABC,
        cycle: Cycle,
        params: Params,
        lm: LossMap,
        idle_paper: bool,
        aux_w: float,
        soc0: float,
        log: FrameSink | None = None,
        peer_timeout_s: float = PEER_TIMEOUT_S,
        peer_poll: Callable[[], object] | None = None,
        keep_trace: bool = True,
        start: tuple[PlantState, PlantPort] | None = None,
        until_step: int | None = None,
        stop_when: Callable[[int, float], bool] | None = None,
        fd: FdBus | None = None,
    ) -> None:
        """`fd`: on the CAN FD bus (with SecOC when it has keys). `start`: the plant's state and its port as a
        snapshot holds them (`hil.bench.snapshot`): the run goes on from that step, without the start handshake
        (the VCU's node is restored beside it, mid-protocol)."""
        if start is None:
            self.port = PlantPort(bus, params, log, wire_fit.scales(params, lm), fd)
            self.port.timing.keep_samples = keep_trace  # a streamed run keeps its timing's sums, not its samples
        else:
            self.port = start[1]
            self.port.attach(bus, log)
        self.peer_poll = peer_poll  # both nodes in this thread: let the VCU node answer (lockstep) or step (real time)
        load_kernels(params, lm)  # before the handshake: a VCU would not wait through a first compile
        self.loop = plant_loop(
            cycle, idle_paper, soc0, aux_w, params, lm, keep_trace, start[0] if start else None, until_step, stop_when
        )
        self.resumed = start is not None
        self.peer_timeout_s = peer_timeout_s
        self.before_step: Callable[[int], None] | None = None  # lockstep: called with k before step k's frames
        self.watch: Callable[[LiveState], None] | None = None  # given the plant's state at most every EVERY_S
        self._watch_at = 0.0
        self._to_kmh = 3.6 / params.motor_rpm_per_ms
        self._cycle = cycle
        self._v_ref_kmh = None  # the cycle's speed per step, resampled for the watcher's first sample only
        self.time_origin: float | None = None  # real time: the monotonic s frames are stamped from (else its start)

    def _handshake(self) -> None:
        """Repeat HIL_TICK(START) until the VCU answers, so that it misses no frame of step 0."""
        port = self.port
        give_up = time.monotonic() + self.peer_timeout_s
        while time.monotonic() < give_up:
            port.bus.send(port.tick_tx.frame([START]))
            if self.peer_poll is not None:
                self.peer_poll()
            answer_by = time.monotonic() + HELLO_EVERY_S
            while (remaining := answer_by - time.monotonic()) > 0.0:
                msg = port.bus.recv(remaining)
                if msg is not None and port.received(msg) == START:
                    return
        raise PeerLostError(f"plant node: no VCU answered HIL_TICK within {self.peer_timeout_s:.1f} s")

    def run_lockstep(self, progress: Callable[[], None] | None = None) -> PlantOutcome:
        loop, port = self.loop, self.port
        if not self.resumed:
            self._handshake()
        request = next(loop)
        before_step = self.before_step
        try:
            while True:
                if before_step is not None:
                    before_step(request.k)
                port.t_s = request.k * TICK_MS * 1e-3
                port.publish(request)
                port.send(port.tick_tx.frame([request.k]))
                sent = time.perf_counter()
                self._await_ack(request.k)
                port.timing.latency_taken(time.perf_counter() - sent)
                check()  # a SIGTERM whose exception an extension lost ends the run here
                if progress is not None:
                    progress()
                if self.watch is not None:
                    self._watched(request)
                request = loop.send(port.allocation(request))
        except StopIteration as done:
            port.send(port.tick_tx.frame([END]))
            if self.peer_poll is not None:
                self.peer_poll()
            return done.value

    def _watched(self, r) -> None:
        """The watcher's sample of step r, if EVERY_S has passed since the last."""
        now = time.monotonic()
        if now < self._watch_at:
            return
        self._watch_at = now + EVERY_S
        if self._v_ref_kmh is None:
            self._v_ref_kmh = self._cycle.resampled_ms(TICK_MS * 1e-3) * 3.6
        port = self.port
        self.watch(LiveState(
            r.k, r.k * TICK_MS * 1e-3, r.speed_rpm * self._to_kmh, float(self._v_ref_kmh[r.k]), r.battery.soc,
            r.battery.v_dc, port.gamma, port.vcu_mode, port.timing.sent + port.timing.received, now,
        ))  # fmt: skip

    def _await_ack(self, k: int) -> None:
        if self.peer_poll is not None:
            self.peer_poll()
        port = self.port
        give_up = time.monotonic() + self.peer_timeout_s
        while True:
            msg = port.bus.recv(max(give_up - time.monotonic(), 0.0))
            if msg is None:
                port.timing.deadline_misses += 1
                raise PeerLostError(f"plant node: no HIL_TICK_ACK for step {k} within {self.peer_timeout_s:.1f} s")
            if port.received(msg) == k:
                return

    def run_realtime(
        self, progress: Callable[[], None] | None = None, period_s: float = 0.01, start: float | None = None
    ) -> PlantOutcome:
        loop, port = self.loop, self.port
        request = next(loop)  # the loop's set-up (the map's lazy tables) before the clock starts
        clock = Periodic(period_s, start)
        if start is not None:
            time.sleep(max(start - time.monotonic(), 0.0))
        heard = time.monotonic()
        origin = clock.start if self.time_origin is None else self.time_origin  # the log's start: wall-clock stamps
        try:
            while True:
                port.t_s = time.monotonic() - origin
                port.publish(request)
                published = time.perf_counter()
                deadline = clock.next_deadline()
                if self.peer_poll is not None:  # the VCU node in this thread: its step, a phase after ours
                    time.sleep(max(deadline - period_s + VCU_PHASE_S - time.monotonic(), 0.0))
                    self.peer_poll()
                last_command = None
                while True:  # to the deadline; a late node still takes what is waiting (else it never hears)
                    remaining = deadline - time.monotonic()
                    msg = port.bus.recv(max(remaining, 0.0))
                    if msg is None:
                        if remaining <= 0.0:
                            break
                        continue
                    heard = time.monotonic()
                    port.t_s = heard - origin
                    port.received(msg)
                    if msg.arbitration_id == COMMAND_IDS[-1]:
                        last_command = time.perf_counter()
                if last_command is not None:  # the VCU keeps its own phase: a period without a command is
                    port.timing.latency_taken(last_command - published)  # counted as a late command
                if time.monotonic() - heard > self.peer_timeout_s:
                    raise PeerLostError(f"plant node: no frame from the VCU for {self.peer_timeout_s:.1f} s")
                check()
                if progress is not None:
                    progress()
                if self.watch is not None:
                    self._watched(request)
                request = loop.send(port.allocation(request))
                clock.wait()
        except StopIteration as done:
            port.send(port.tick_tx.frame([END]))
            port.timing.deadline_misses += clock.misses
            return done.value
