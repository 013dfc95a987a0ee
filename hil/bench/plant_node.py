"""The plant as bus nodes: driver, BMS and four inverters on one bus interface.

It drives `plant.simulate.plant_loop` (the same physics as the offline loop):
each step it sends DRIVER_DEMAND, BMS_STATUS, BMS_LIMITS (every 10th step) and
the four INV_xx_STATUS, takes the VCU's commands through the same receive path
as the firmware's, and applies them as four inverters would: a command with
enable 0 or mode OFF gives 0 Nm, and an inverter without a valid command for
more than 3 steps goes to 0 Nm on its own.  The plant models one front and one
rear motor (no yaw): the front takes the mean of FL and FR, the rear of RL and RR.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import can

from firmware_model.config import CMD_OFF, TICK_MS
from firmware_model.tx_map import COMMAND_IDS, STATUS_ID
from firmware_model.wire_layout import BMS_LIMITS, BMS_STATUS, DRIVER_DEMAND
from firmware_model.wire_rx import WireReceiver
from hil.bench import plant_signals as signals
from hil.bench.buslog import BusLog
from hil.bench.clock import (
    END,
    HELLO_EVERY_S,
    PEER_TIMEOUT_S,
    START,
    TICK,
    TICK_ACK,
    VCU_PHASE_S,
    PeerLostError,
    Periodic,
)
from hil.bench.frames import Transmitter, accept_only
from hil.bench.timing import Timing
from plant.allocation import Allocation, applied
from plant.battery import BatteryModel
from plant.cycle import Cycle
from plant.maps import LossMap
from plant.params import Params
from plant.simulate import PlantOutcome, StepRequest, plant_loop

COMMAND_TIMEOUT_STEPS = 3


TICK_ID = TICK_ACK.frame_id
VCU_IDS = (*COMMAND_IDS, STATUS_ID, TICK_ID)


class Inverters:
    """What the four inverters do with the commands they last received."""

    def __init__(self) -> None:
        self.setpoint_nm = [0.0, 0.0, 0.0, 0.0]
        self.age = [COMMAND_TIMEOUT_STEPS + 1] * 4
        self.enabled = [False] * 4

    def command(self, wheel: int, raw: list[int]) -> None:
        _, _, enable, mode, setpoint = raw
        self.enabled[wheel] = enable == 1 and mode != CMD_OFF
        self.setpoint_nm[wheel] = setpoint * signals.SETPOINT_NM if self.enabled[wheel] else 0.0
        self.age[wheel] = 0

    def torques_nm(self) -> list[float]:
        out = []
        for w in range(4):
            timed_out = self.age[w] > COMMAND_TIMEOUT_STEPS
            out.append(0.0 if timed_out else self.setpoint_nm[w])
            self.age[w] += 1
        return out


class PlantNode:
    def __init__(
        self,
        bus: can.BusABC,
        cycle: Cycle,
        params: Params,
        lm: LossMap,
        idle_paper: bool,
        aux_w: float,
        soc0: float,
        log: BusLog | None = None,
        peer_timeout_s: float = PEER_TIMEOUT_S,
        peer_poll: Callable[[], object] | None = None,
    ) -> None:
        self.bus = bus
        self.peer_poll = peer_poll  # both nodes in this thread: let the VCU node answer (lockstep) or step (real time)
        self.hears = accept_only(bus, VCU_IDS)  # the VCU's messages and the lockstep acknowledgement
        self.loop = plant_loop(cycle, idle_paper, soc0, aux_w, params, lm)
        self.driveline = params.driveline
        self.bms = BatteryModel(params.battery)
        self.log = log
        self.peer_timeout_s = peer_timeout_s
        self.tx_driver, self.tx_bms, self.tx_limits = (Transmitter(m) for m in (DRIVER_DEMAND, BMS_STATUS, BMS_LIMITS))
        self.inverter_tx = [Transmitter(layout) for layout in signals.INVERTERS]
        self.tick_tx = Transmitter(TICK)
        self.rx = WireReceiver()
        self.inverters = Inverters()
        self.gamma = 0.5
        self.strategy = -1  # Vcu_Strategy as last reported
        self.timing = Timing()
        self.t_s = 0.0  # time stamped on frames: simulated (lockstep) or monotonic since start (real time)

    # -- frames -----------------------------------------------------------------
    def _send(self, msg: can.Message) -> None:
        self.bus.send(msg)
        self.timing.sent += 1
        self.timing.arrivals[msg.arbitration_id].append(self.t_s)
        if self.log is not None:
            self.log.write(msg, self.t_s, is_rx=False)

    def _publish(self, r: StepRequest) -> None:
        send = self._send
        send(self.tx_driver.frame(signals.driver(r.demand_nm)))
        send(self.tx_bms.frame(signals.bms_status(r.battery)))
        if r.k % signals.LIMITS_EVERY == 0:
            send(self.tx_limits.frame(signals.bms_limits(self.bms, r.battery.soc)))
        enabled, inverter = self.inverters.enabled, signals.inverter
        for w, tx in enumerate(self.inverter_tx):
            axle = w >> 1  # FL, FR front; RL, RR rear
            send(tx.frame(inverter(enabled[w], r.speed_rpm, r.actual_nm[axle], r.dc_current_a[axle])))

    def _received(self, msg: can.Message) -> int | None:
        """File one frame from the VCU; the tick number if it was HIL_TICK_ACK."""
        fid = msg.arbitration_id
        if fid not in self.hears or msg.is_extended_id:
            return None  # not ours: an acceptance filter drops it
        got = self.rx.receive(fid, msg.data)
        if got is not None and fid == TICK_ID and got[1][2] == START:
            return START  # the start handshake: its repeats depend on wall time, so neither logged nor counted
        timing = self.timing
        timing.received += 1
        if self.log is not None:
            self.log.write(msg, self.t_s, is_rx=True)
        if got is None:
            why = self.rx.last_rejection.name.lower()
            timing.rejected[why] = timing.rejected.get(why, 0) + 1
            return None
        raw = got[1]
        timing.arrivals[fid].append(self.t_s)
        if fid in COMMAND_IDS:
            self.inverters.command(fid - COMMAND_IDS[0], raw)
        elif fid == STATUS_ID:
            self.strategy, self.gamma = raw[3], raw[4] * signals.GAMMA_PER_RAW
        elif fid == TICK_ID:
            return raw[2]
        return None

    def _allocation(self, r: StepRequest) -> Allocation | None:
        if r.live is None:
            return None
        t = self.inverters.torques_nm()
        return applied(0.5 * (t[0] + t[1]), 0.5 * (t[2] + t[3]), self.gamma, r.demand_nm, self.driveline)

    # -- clocks -----------------------------------------------------------------
    def _handshake(self) -> None:
        """Repeat HIL_TICK(START) until the VCU answers, so that it misses no frame of step 0."""
        give_up = time.monotonic() + self.peer_timeout_s
        while time.monotonic() < give_up:
            self.bus.send(self.tick_tx.frame([START]))
            if self.peer_poll is not None:
                self.peer_poll()
            answer_by = time.monotonic() + HELLO_EVERY_S
            while (remaining := answer_by - time.monotonic()) > 0.0:
                msg = self.bus.recv(remaining)
                if msg is not None and self._received(msg) == START:
                    return
        raise PeerLostError(f"plant node: no VCU answered HIL_TICK within {self.peer_timeout_s:.1f} s")

    def run_lockstep(self, progress: Callable[[], None] | None = None) -> PlantOutcome:
        loop = self.loop
        self._handshake()
        request = next(loop)
        try:
            while True:
                self.t_s = request.k * TICK_MS * 1e-3
                self._publish(request)
                self._send(self.tick_tx.frame([request.k]))
                sent = time.perf_counter()
                self._await_ack(request.k)
                self.timing.latency_s.append(time.perf_counter() - sent)
                if progress is not None:
                    progress()
                request = loop.send(self._allocation(request))
        except StopIteration as done:
            self._send(self.tick_tx.frame([END]))
            if self.peer_poll is not None:
                self.peer_poll()
            return done.value

    def _await_ack(self, k: int) -> None:
        if self.peer_poll is not None:
            self.peer_poll()
        give_up = time.monotonic() + self.peer_timeout_s
        while True:
            msg = self.bus.recv(max(give_up - time.monotonic(), 0.0))
            if msg is None:
                self.timing.deadline_misses += 1
                raise PeerLostError(f"plant node: no HIL_TICK_ACK for step {k} within {self.peer_timeout_s:.1f} s")
            if self._received(msg) == k:
                return

    def run_realtime(
        self, progress: Callable[[], None] | None = None, period_s: float = 0.01, start: float | None = None
    ) -> PlantOutcome:
        loop = self.loop
        request = next(loop)  # the loop's set-up (the map's lazy tables) before the clock starts
        clock = Periodic(period_s, start)
        if start is not None:
            time.sleep(max(start - time.monotonic(), 0.0))
        heard = time.monotonic()
        try:
            while True:
                self.t_s = time.monotonic() - clock.start
                self._publish(request)
                published = time.perf_counter()
                deadline = clock.next_deadline()
                if self.peer_poll is not None:  # the VCU node in this thread: its step, a phase after ours
                    time.sleep(max(deadline - period_s + VCU_PHASE_S - time.monotonic(), 0.0))
                    self.peer_poll()
                last_command = None
                while (remaining := deadline - time.monotonic()) > 0.0:
                    msg = self.bus.recv(remaining)
                    if msg is None:
                        continue
                    heard = time.monotonic()
                    self.t_s = heard - clock.start
                    self._received(msg)
                    if msg.arbitration_id == COMMAND_IDS[-1]:
                        last_command = time.perf_counter()
                if last_command is not None:  # the VCU keeps its own phase: a period without a command is
                    self.timing.latency_s.append(last_command - published)  # counted as a late command
                if time.monotonic() - heard > self.peer_timeout_s:
                    raise PeerLostError(f"plant node: no frame from the VCU for {self.peer_timeout_s:.1f} s")
                if progress is not None:
                    progress()
                request = loop.send(self._allocation(request))
                clock.wait()
        except StopIteration as done:
            self._send(self.tick_tx.frame([END]))
            self.timing.deadline_misses += clock.misses
            return done.value
