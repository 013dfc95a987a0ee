"""One HIL run: the plant node and the VCU node on a python-can bus, lockstep or real time.

`run_in_process` puts both nodes in this process (the virtual bus, or any
interface whose instances hear each other), in turn in one thread or the VCU
in a thread of its own;
`run_plant` and `run_vcu` are the two halves for two processes
(`shuttle-hil plant`, `shuttle-hil ecu`).
"""

from __future__ import annotations

import contextlib
import logging
import threading
import time
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import can

from dbc.scaling import Scales
from firmware_model.config import STRATEGY_NAMES
from firmware_model.secoc_port import FdBus
from hil.bench.bus_config import BusConfig
from hil.bench.buslog import BusLog, start_time_s
from hil.bench.clock import CLOCKS, PEER_TIMEOUT_S, VCU_PHASE_S, realtime_interpreter
from hil.bench.live import LiveState
from hil.bench.plant_node import PlantNode
from hil.bench.signal_export import FrameRecorder, Tee, channels, check_signals_path
from hil.bench.signal_export import write as write_signals
from hil.bench.signals import deferred
from hil.bench.snapshot import Snapshot, SnapshotError, take
from hil.bench.timing import Timing
from hil.bench.vcu_node import VcuNode, logic_for
from plant import wire_fit
from plant.cycle import Cycle
from plant.maps import LossMap
from plant.params import Params
from plant.simulate import TAKE_STATE, PlantOutcome, SimResult, checked_aux_w, make_result
from plant.split import require_split

logger = logging.getLogger(__name__)


@dataclass
class HilResult:
    result: SimResult
    timing: dict[str, Any]  # the summary (`Timing.summary`), as `--json` prints it
    samples: Timing  # what it summarises: arrival times per message, latencies
    dtc_image: bytes | None = None  # the VCU's DTC memory at the end (`firmware_model.dtc`), if its logic has one


def fd_bus(bus: BusConfig, secoc_keys: Mapping[str, bytes] | None) -> FdBus | None:
    """The nodes' CAN FD settings for a resolved bus: the FD bus (`--fd`), with SecOC when keys are given."""
    if secoc_keys is not None and not bus.fd:
        raise ValueError("SecOC needs the CAN FD bus: give --fd with --secoc (a classical frame has no room for it)")
    return FdBus(secoc_keys) if bus.fd else None


def _check_clock(clock: str) -> None:
    if clock not in CLOCKS:
        raise ValueError(f"unknown clock '{clock}' (choose from {', '.join(CLOCKS)})")


def run_in_process(
    cycle: Cycle,
    strategy: str,
    vcu,
    controller_name: str,
    params: Params,
    lm: LossMap,
    idle_loss: str = "paper",
    soc0: float = 0.20,
    aux_w: float | None = None,
    bus: BusConfig | None = None,
    clock: str = "lockstep",
    log_path: Path | None = None,
    progress: Callable[[], None] | None = None,
    peer_timeout_s: float = PEER_TIMEOUT_S,
    vcu_thread: bool = False,
    log_filters: Sequence[Mapping[str, Any]] = (),
    watch: Callable[[LiveState], None] | None = None,
    signals_path: Path | None = None,
    wrap: Callable[[can.BusABC, str], Any] | None = None,
    keep_trace: bool = True,
    start: Snapshot | None = None,
    until_step: int | None = None,
    snapshot_steps: Collection[int] = (),
    on_snapshot: Callable[[Snapshot], None] | None = None,
    stop_when: Callable[[int, float], bool] | None = None,
    secoc_keys: Mapping[str, bytes] | None = None,
) -> HilResult:
    """Both nodes in this process, each on its own python-can Bus; the plant's result and the bench's timing.

    By default both nodes run in this thread, in turn.  Lockstep: the plant
    sends its frames and HIL_TICK, the VCU node answers what is waiting on its
    bus, the plant reads the answer.  Real time: the plant sends at each 10 ms
    deadline, the VCU node steps on what has arrived 1 ms later (`VCU_PHASE_S`),
    the plant reads the commands until its next deadline.  The frames are the
    same as with `vcu_thread=True` (the VCU in a thread of its own); what one
    thread spares is the interpreter's hand-offs between threads (about 270 us
    a step in lockstep; in real time, wake-ups that wait for the GIL), but a VCU
    that hangs then hangs the run (in a thread it is reported).  `wrap(bus, node)`
    puts something between a node ("plant", "vcu") and its bus (`hil.faults.inject.FaultyBus`).
    Without `keep_trace` the plant streams its steps into the run's figures (`plant.trace`).

    Snapshots (`hil.bench.snapshot`; lockstep in one thread): `on_snapshot` gets one at the start of each
    step of `snapshot_steps`; from `start` the run goes on from its step (its VCU and state: `vcu` is not
    used), to the end of the cycle or before step `until_step`.  `stop_when(k, speed_ms)` ends any run
    before step k (`plant.simulate.plant_loop`). On the CAN FD bus (`bus.fd`) the secured messages are FD
    frames, authenticated with `secoc_keys` (sender -> key, `hil.bench.secoc_keys`) when given.
    """
    _check_clock(clock)
    if (start is not None or snapshot_steps) and (clock != "lockstep" or vcu_thread):
        raise SnapshotError("snapshots are taken and restored under the lockstep clock with both nodes in one thread")
    aux_w = checked_aux_w(params, soc0, aux_w)
    scales = wire_fit.scales(params, lm)  # the vehicle's wire: one it cannot be carried on is refused here
    bus = (bus or BusConfig()).resolved().own_channel()
    fd = fd_bus(bus, secoc_keys)
    logger.info("both nodes on %s channel %s at %d bit/s, %s clock", bus.interface, bus.channel, bus.bitrate, clock)
    keep_trace = keep_trace or signals_path is not None
    lockstep = clock == "lockstep"
    with contextlib.ExitStack() as held:  # released however the run ends, in the reverse order
        with deferred():  # a signal while they are acquired comes once they are held
            log, recorder, sink, origin = _sinks(log_path, log_filters, clock, signals_path, params, fd is not None)
            if sink is not None:
                held.callback(sink.close)
            plant_bus = held.enter_context(bus.open())
            vcu_bus = held.enter_context(bus.open())
        plant_io, vcu_io = (wrap(plant_bus, "plant"), wrap(vcu_bus, "vcu")) if wrap else (plant_bus, vcu_bus)
        restored = start.restore() if start is not None else None
        vcu_node = VcuNode(vcu_io, vcu, peer_timeout_s, logic=restored[2] if restored else None, fd=fd)
        held.callback(vcu_node.close)
        node = PlantNode(
            plant_io, cycle, params, lm, idle_loss == "paper", aux_w, soc0, sink, peer_timeout_s,
            None if vcu_thread else vcu_node.poll if lockstep else vcu_node.step_now, keep_trace,
            restored[:2] if restored else None, until_step, stop_when, fd,
        )  # fmt: skip
        node.watch, node.time_origin = watch, origin[1]
        if snapshot_steps and on_snapshot is not None:
            node.before_step = _snapshotter(node, vcu_node, frozenset(snapshot_steps), on_snapshot)
        outcome = _run_both(node, vcu_node, lockstep, vcu_thread, progress, peer_timeout_s)
        dtc_image = vcu_node.logic.dtc_image() if hasattr(vcu_node.logic, "dtc_image") else None
    result = make_result(cycle, strategy, idle_loss, controller_name, aux_w, soc0, params, outcome)
    timing = _timing(node, clock, bus, log) | {
        "vcu_steps": vcu_node.steps, "vcu_frames_foreign": vcu_node.foreign,
        # real time with the VCU in a thread of its own, its clock's misses; else it steps when the plant calls
        "vcu_deadline_misses": vcu_node.misses if vcu_thread and not lockstep else None,
    }  # fmt: skip
    timing["signals"] = _export(signals_path, recorder, result, origin[0], scales, fd is not None)
    return HilResult(result, timing, node.port.timing, dtc_image)


def _sinks(log_path: Path | None, log_filters, clock: str, signals_path: Path | None, params: Params, fd: bool):
    """The bus log (on the FD bus, in a format that keeps its frames' flags), the frame recorder for the time
    series, what the plant writes its frames to (either, both, or None), and the run's start as (wall-clock,
    monotonic) s: what a frame's bench time is counted from."""
    if signals_path is not None:
        check_signals_path(signals_path)
    vehicle = f"vehicle {params.name}, sha {params.sha}"
    log = BusLog(log_path, filters=log_filters, clock=clock, note=vehicle, fd=fd) if log_path is not None else None
    recorder = FrameRecorder() if signals_path is not None else None
    sink = Tee(log, recorder) if recorder is not None else log
    origin = (log.start_s, log.start_mono) if log is not None else (start_time_s(), time.monotonic())
    return log, recorder, sink, origin


def _export(path: Path | None, recorder: FrameRecorder | None, result: SimResult, start_s: float, scales: Scales,
            fd: bool):  # fmt: skip
    """The run's time series written (`hil.bench.signal_export`): its path and channel count, or None."""
    if path is None or recorder is None:
        return None
    written = write_signals(path, channels(recorder, result.trace, scales, fd), start_s)
    logger.info("time series %s: %d channels", path, written)
    return {"path": str(path), "channels": written}


def _snapshotter(
    node: PlantNode, vcu_node: VcuNode, steps: frozenset[int], on_snapshot: Callable[[Snapshot], None]
) -> Callable[[int], None]:
    def before_step(k: int) -> None:
        if k in steps:
            on_snapshot(take(node.loop.send(TAKE_STATE), node.port, vcu_node.logic))

    return before_step


def _run_both(
    node: PlantNode,
    vcu_node: VcuNode,
    lockstep: bool,
    vcu_thread: bool,
    progress: Callable[[], None] | None,
    peer_timeout_s: float,
) -> PlantOutcome:
    """Both nodes to the end of the run, in this thread (the plant polls the VCU node) or the VCU in a thread
    of its own, whose failure is raised here."""
    failure: list[BaseException] = []

    def vcu_main(start: float) -> None:
        try:
            vcu_node.run_lockstep() if lockstep else vcu_node.run_realtime(start=start + VCU_PHASE_S)
        except BaseException as exc:  # reported by the plant's thread
            failure.append(exc)

    thread: threading.Thread | None = None
    try:
        with realtime_interpreter(not lockstep):  # collects first: before the common start is taken
            start = time.monotonic() + 0.05  # real time: both periods from here, the VCU a phase behind
            if vcu_thread:
                thread = threading.Thread(target=vcu_main, args=(start,), name="vcu-node", daemon=True)
                thread.start()
            outcome = node.run_lockstep(progress) if lockstep else node.run_realtime(progress, start=start)
    except BaseException:
        if failure:
            raise failure[0] from None
        raise
    if thread is not None:
        thread.join(peer_timeout_s)
    if failure:
        raise failure[0]
    return outcome


def _timing(node: PlantNode, clock: str, bus: BusConfig, log: BusLog | None) -> dict[str, Any]:
    """The timing summary, the bus, and the log written (its path, frames and wall-clock start), if any."""
    written = None if log is None else {"path": str(log.path), "frames": log.frames, "start_unix_s": log.start_s}
    if written:
        logger.info("bus log %s: %d frames", log.path, log.frames)
    return node.port.timing.summary() | {
        "clock": clock, "interface": bus.interface, "channel": bus.channel, "bitrate": bus.bitrate,
        "fd": bool(bus.fd), "log": written,
    }  # fmt: skip


def run_plant(
    cycle: Cycle,
    params: Params,
    lm: LossMap,
    idle_loss: str,
    soc0: float,
    aux_w: float | None,
    bus: BusConfig,
    clock: str = "lockstep",
    log_path: Path | None = None,
    progress: Callable[[], None] | None = None,
    peer_timeout_s: float = PEER_TIMEOUT_S,
    keep_trace: bool = True,
    log_filters: Sequence[Mapping[str, Any]] = (),
    watch: Callable[[LiveState], None] | None = None,
    signals_path: Path | None = None,
    secoc_keys: Mapping[str, bytes] | None = None,
) -> HilResult:
    """The plant half of a two-process run; the strategy is what the VCU reports in VCU_STATUS."""
    _check_clock(clock)
    require_split(params.driveline, params.name)  # the plant's nodes drive both axles
    aux_w = checked_aux_w(params, soc0, aux_w)
    scales = wire_fit.scales(params, lm)  # the vehicle's wire: one it cannot be carried on is refused here
    bus = bus.resolved()
    fd = fd_bus(bus, secoc_keys)
    logger.info("plant node on %s channel %s at %d bit/s, %s clock", bus.interface, bus.channel, bus.bitrate, clock)
    keep_trace = keep_trace or signals_path is not None
    with contextlib.ExitStack() as held:
        with deferred():
            log, recorder, sink, origin = _sinks(log_path, log_filters, clock, signals_path, params, fd is not None)
            if sink is not None:
                held.callback(sink.close)
            can_bus = held.enter_context(bus.open())
        node = PlantNode(
            can_bus, cycle, params, lm, idle_loss == "paper", aux_w, soc0, sink, peer_timeout_s, keep_trace=keep_trace,
            fd=fd,
        )  # fmt: skip
        node.watch, node.time_origin = watch, origin[1]
        with realtime_interpreter(clock == "realtime"):
            outcome = (node.run_lockstep if clock == "lockstep" else node.run_realtime)(progress)
    strategy = STRATEGY_NAMES[node.port.strategy] if 0 <= node.port.strategy < len(STRATEGY_NAMES) else "unknown"
    result = make_result(cycle, strategy, idle_loss, "remote", aux_w, soc0, params, outcome)
    timing = _timing(node, clock, bus, log) | {"signals": _export(signals_path, recorder, result, origin[0], scales,
                                                                  fd is not None)}  # fmt: skip
    return HilResult(result, timing, node.port.timing)


def run_vcu(
    vcu, bus: BusConfig, clock: str = "lockstep", peer_timeout_s: float = PEER_TIMEOUT_S, xcp: bool = True,
    secoc_keys: Mapping[str, bytes] | None = None,
) -> VcuNode:  # fmt: skip
    """The VCU half of a two-process run, until the plant ends it; the node (its `steps`, `foreign`). Without
    `xcp` a VCU with an XCP slave does not hear XCP_CMD."""
    _check_clock(clock)
    bus = bus.resolved()
    fd = fd_bus(bus, secoc_keys)
    with contextlib.ExitStack() as held:
        with deferred():
            can_bus = held.enter_context(bus.open())
        logic = logic_for(vcu, fd)  # the firmware's process, if it has one (PIL), stopped by `close`
        held.callback(logic.close)
        if not xcp:
            logic.tool_ids = ()
        node = VcuNode(can_bus, vcu, peer_timeout_s, logic=logic)
        with realtime_interpreter(clock == "realtime"):
            node.run_lockstep() if clock == "lockstep" else node.run_realtime()
    return node
