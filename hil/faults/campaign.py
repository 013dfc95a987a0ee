"""The reliability campaign: the fault matrix times seeds over a cycle, lockstep, in a process pool.

Each scenario is one HIL run (virtual bus, lockstep, Python firmware, vdclink) with one fault from
`hil.faults.inject`, against the same cycle without a fault. The fault-free run goes first, in this process, and
takes a snapshot (`hil.bench.snapshot`) at every scenario's start; each scenario then runs from its snapshot over
its window only: the fault's steps, `SETTLE_STEPS` after them, and on until the vehicle is back on the fault-free
run's trajectory (its speed within `REJOIN_KMH` for `REJOIN_STEPS` in a row), from where the rest of the cycle
costs what it costs without the fault.  `windowed=False` runs the whole cycle from t = 0, as the campaign first
did (the same verdicts and energies, tests/test_faults.py).  The VCU's frames of the run are recorded as it sends
them (before any fault), and judged:
- detected, detection_ms: from the fault's onset (the first step at which it
  changed a frame) to the VCU_STATUS that reports a fault flag or a mode other
  than NORMAL (brake override is not a fault), the onset's own step counting 10 ms;
- reaction: the worst mode it took, `none`, `degraded` or `safe`;
- recovery_ms: from the fault's end to the step from which the VCU stays in
  NORMAL without a fault flag to the end of the run (None if it never does);
- energy_change_pct: battery energy from t = 0 to the run's end against the
  fault-free run's over the same steps, as a share of the fault-free cycle's;
- max_torque_error_nm: the largest difference, any wheel and step, between the
  torque commands and the fault-free run's;
- limit_violations: commands above the motor's true motoring limit or below its
  true generating limit at the plant's speed and V_dc of that step (from the
  loss map, not the VCU's tables), or outside the DBC range; must be 0;
- ftti_ms, within_ftti: the detection time the design states for the fault
  (`FTTI_MS`), None where it states none;
- dtcs, dtc_expected, dtc_ok: the DTCs the run set beyond the fault-free run's, the one the fault kind must
  set, and whether it did (`hil.faults.dtc_verdict`).
"""

from __future__ import annotations

import random
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from dbc.scaling import Scales
from firmware_model.config import (
    FLT_BRAKE_OVERRIDE,
    NORMAL,
    SAFE,
    SPEED_TOLERANCE_RAW,
    TICK_MS,
    TIMEOUT_TICKS,
)
from firmware_model.secoc_port import SECURED_IDS, FdBus
from firmware_model.tx_map import COMMAND_IDS, STATUS_ID, fault_word
from firmware_model.wire_codec import CODECS
from firmware_model.wire_layout import INV_FL_STATUS, MESSAGES, VCU_TRQ_CMD_FL
from hil.batch.executor import DaskExecutor, Executor, Task
from hil.bench.bus_config import BusConfig
from hil.bench.frames import scale
from hil.bench.run import run_in_process
from hil.bench.snapshot import Snapshot
from hil.ecu.fixed_controller import VcuBuild, calibration_for
from hil.faults import attack_verdict, dtc_verdict
from hil.faults.attacks import ATTACKS
from hil.faults.inject import Fault, FaultyBus, Injector
from plant.cycle import Cycle
from plant.gamma_tables import vdc_plausibility_v
from plant.maps import LossMap, default_map
from plant.params import DEFAULT, DT_S, Params

MODES = ("none", "degraded", "safe")
FAULT_DURATION_STEPS = 200  # 2 s
SETTLE_STEPS = 300  # after the fault: time to recover before the run ends
REJOIN_KMH = 0.001  # a window's run ends when its speed is this close to the fault-free run's ...
REJOIN_STEPS = 100  # ... for this many steps in a row (1 s)
_TIMEOUT_MS = (TIMEOUT_TICKS[0] + 1) * TICK_MS  # a 10 ms message missing: stale on the 4th step
DRIFT_RPM_PER_S = 200.0
SPEED_TOLERANCE_RPM = SPEED_TOLERANCE_RAW * scale(INV_FL_STATUS, "Inv_MotorSpeed")

# the fault matrix: kind -> (target, parameters, stated detection time in ms or None)
MATRIX: dict[str, tuple[str, dict[str, float], float | None]] = {
    "loss": ("INV_FL_STATUS", {"rate": 0.5}, None),  # random: a timeout needs 3 losses in a row
    "loss_burst": ("all", {}, _TIMEOUT_MS),  # stale: no valid frame for more than 3 periods
    # half the frames late by 2 steps: an overtaken one arrives with an old counter, rejected in its step (the
    # effect's start: late frames in order cannot be told from fresh ones, `hil.faults.inject`)
    "delay": ("BMS_STATUS", {"rate": 0.5, "delay_steps": 2}, TICK_MS),
    "duplicate": ("DRIVER_DEMAND", {}, TICK_MS),  # the copy repeats its counter
    "bit_flip": ("INV_RL_STATUS", {"rate": 1.0}, TICK_MS),  # the CRC catches it at once (RL: every vehicle has it)
    "stale": ("DRIVER_DEMAND", {}, TICK_MS),  # a repeated counter at once, then a timeout
    "wrong_dlc": ("BMS_STATUS", {}, _TIMEOUT_MS),
    "babbling": ("all", {"load": 0.9}, _TIMEOUT_MS),
    "bus_off": ("INV_RL", {}, _TIMEOUT_MS),
    "speed_drift": ("INV_FL_STATUS", {"value": DRIFT_RPM_PER_S}, 1e3 * SPEED_TOLERANCE_RPM / DRIFT_RPM_PER_S + TICK_MS),
    "vdc_high": ("BMS_STATUS", {"value": 10.0}, TICK_MS),  # off OCV(SOC) - R I by more than the band: at once
    # the attacks (`hil.faults.attacks`; with SecOC each forged or replayed frame is refused in its step)
    "forged_demand": ("DRIVER_DEMAND", {}, TICK_MS),
    "forged_limit": ("BMS_LIMITS", {}, TICK_MS),
    "replay": ("DRIVER_DEMAND", {}, TICK_MS),
    "freshness_jump": ("DRIVER_DEMAND", {}, TICK_MS),
    "flood": ("all", {"load": 0.97}, _TIMEOUT_MS),
    "wrong_key": ("INV_FL", {}, _TIMEOUT_MS),
}
FAULTS = tuple(k for k in MATRIX if k not in ATTACKS)  # the default matrix; `ATTACKS` on demand
VDC_HIGH_BANDS = 2.0  # vdc_high is at least this many of the vehicle's plausibility bands (the bus's is 10.7 V)


def _sized(kind: str, params: dict[str, float], vehicle: Params) -> dict[str, float]:
    """A fault's parameters on this vehicle: vdc_high beyond its V_dc plausibility band."""
    if kind != "vdc_high":
        return params
    return params | {"value": max(params["value"], VDC_HIGH_BANDS * vdc_plausibility_v(vehicle))}


@dataclass(frozen=True)
class Scenario:
    fault: Fault
    seed: int


def label(s: Scenario) -> str:
    """What a report, a retry note and a journal call the scenario."""
    return f"{s.fault.kind} seed {s.seed}"


class Recorder:
    """The VCU's commands and status per step of [first_step, first_step + steps), as it sends them (before any
    fault)."""

    def __init__(self, steps: int, first_step: int = 0) -> None:
        self.first_step = first_step
        self.setpoint = np.zeros((steps, 4), dtype=np.int64)
        self.mode = np.full(steps, SAFE, dtype=np.int64)
        self.flags = np.zeros(steps, dtype=np.int64)

    def trimmed(self, steps: int) -> Recorder:
        """Its first `steps` steps (a run that ended before the steps it was made for)."""
        out = Recorder(0, self.first_step)
        out.setpoint, out.mode, out.flags = self.setpoint[:steps], self.mode[:steps], self.flags[:steps]
        return out

    def frame(self, step: int, frame_id: int, data: bytes) -> None:
        step -= self.first_step
        if not 0 <= step < len(self.mode):
            return
        raw = CODECS[frame_id].unpack(data[: MESSAGES[frame_id].dlc] if frame_id in SECURED_IDS else data)
        if raw is None:
            return
        if frame_id == STATUS_ID:
            self.mode[step], self.flags[step] = raw[2], fault_word(raw)
        elif frame_id in COMMAND_IDS:
            self.setpoint[step, frame_id - COMMAND_IDS[0]] = raw[4]


class RecordingBus(FaultyBus):
    """The VCU's wrapper: records each frame, then hands it to the injector."""

    def __init__(self, inner, injector: Injector, recorder: Recorder) -> None:
        super().__init__(inner, injector, "vcu")
        self.recorder = recorder

    def send(self, msg, timeout: float | None = None) -> None:
        self.recorder.frame(self.injector.tick, msg.arbitration_id, bytes(msg.data))
        super().send(msg, timeout)


def matrix(
    cycle: Cycle, seeds: int, kinds: tuple[str, ...] = FAULTS, params: Params = DEFAULT
) -> list[Scenario]:
    """Every fault kind times `seeds` seeds on this vehicle; each seed starts the fault at its own moving step of
    the cycle."""
    steps = cycle.steps(DT_S)
    moving = np.flatnonzero(cycle.resampled_ms(DT_S)[:steps] > 3.0)  # above ~11 km/h
    window = moving[(moving >= 2 * TIMEOUT_TICKS[2]) & (moving < steps - FAULT_DURATION_STEPS - SETTLE_STEPS)]
    if window.size == 0:
        raise ValueError(
            f"cycle '{cycle.name}' is too short for the campaign: a fault needs {FAULT_DURATION_STEPS} steps "
            f"of driving and {SETTLE_STEPS} to settle"
        )
    out = []
    for kind in kinds:
        target, fault_params, _ = MATRIX[kind]
        fault_params = _sized(kind, fault_params, params)
        for seed in range(seeds):
            start = int(window[random.Random(f"{kind}/{seed}").randrange(window.size)])
            out.append(Scenario(Fault(kind, start, FAULT_DURATION_STEPS, target, **fault_params), seed))
    return out


@dataclass
class Run:
    energy_kj: float  # battery energy from t = 0 to the run's end
    speed_error_kmh: float
    recorder: Recorder  # the run's steps: the whole cycle, or a window
    limits_nm: tuple[np.ndarray, np.ndarray]  # the true (motoring, generating) limit per step of the recorder's
    first_effect: int | None  # the first step at which the fault changed a frame (None: never, or no fault)
    setpoint_nm: float  # one count of TrqCmd_Setpoint on the vehicle's wire; also the limits' tolerance (rounding)
    energy_to_kj: np.ndarray | None = None  # the fault-free run: battery energy from t = 0 to the end of each step
    speed_ms: np.ndarray | None = None  # the fault-free run: the speed at the start of each step
    dtc_image: bytes | None = None  # the VCU's DTC memory at the run's end
    demand_nm: np.ndarray | None = None  # the driver's wheel-torque demand per step of the recorder's
    wheel_nm: np.ndarray | None = None  # the wheel torque the commands of each step ask for (through the gear)


def _rejoined(from_step: int, speed_ms: np.ndarray) -> Callable[[int, float], bool]:
    """From step `from_step` on: true once the speed has been within REJOIN_KMH of the fault-free run's
    (`speed_ms`, one per step of the cycle) for REJOIN_STEPS steps in a row."""
    tolerance_ms = REJOIN_KMH / 3.6
    close = 0

    def stop(k: int, speed: float) -> bool:
        nonlocal close
        if k < from_step:
            return False
        close = close + 1 if abs(speed - speed_ms[k]) <= tolerance_ms else 0
        return close >= REJOIN_STEPS

    return stop


def run_one(
    cycle: Cycle,
    fault: Fault | None,
    seed: int,
    lm: LossMap | None = None,
    firmware: VcuBuild | None = None,
    start: Snapshot | None = None,
    rejoin: tuple[int, np.ndarray] | None = None,
    snapshot_steps: Collection[int] = (),
    on_snapshot: Callable[[Snapshot], None] | None = None,
    params: Params = DEFAULT,
    fd: FdBus | None = None,
) -> Run:
    """One run of the vehicle's vdclink VCU (the Python model unless `firmware` says otherwise) with this fault:
    the whole cycle, or from the snapshot `start` (whose VCU it runs) until, from step `rejoin[0]` on, it is back
    on the fault-free speeds `rejoin[1]` (the whole cycle's); on the CAN FD bus with `fd` (SecOC with its
    keys)."""
    lm = lm or default_map(params)
    firmware = firmware or _python_model(params, lm)
    first = start.step if start is not None else 0
    steps = cycle.steps(DT_S) - first
    scales = Scales(*firmware.cal.wire_steps)
    injector = Injector([fault] if fault else [], seed, first, scales, fd)
    recorder = Recorder(steps, first)

    def wrap(bus, node: str):
        return RecordingBus(bus, injector, recorder) if node == "vcu" else FaultyBus(bus, injector, node)

    vcu = None if start is not None else firmware.make("vdclink")
    hil = run_in_process(
        cycle, "vdclink", vcu, firmware.kind, params, lm, wrap=wrap, start=start, snapshot_steps=snapshot_steps,
        on_snapshot=on_snapshot, stop_when=_rejoined(*rejoin) if rejoin is not None else None,
        bus=BusConfig(fd=fd is not None or None), secoc_keys=fd.keys if fd is not None else None,
    )  # fmt: skip
    trace = hil.result.trace
    speed_ms = trace.speed_kmh / 3.6
    limits = lm.torque_limits_nm(speed_ms * params.motor_rpm_per_ms, trace.v_dc)
    fault_free = start is None and fault is None
    kept = recorder.trimmed(len(speed_ms))
    setpoint_nm = scale(VCU_TRQ_CMD_FL, "TrqCmd_Setpoint", scales)
    shaft_nm = kept.setpoint * setpoint_nm
    d = params.driveline  # Eq. 6 per motor: through the gear, its efficiency against the flow of power
    wheel_nm = (shaft_nm * d.gear_ratio * np.where(shaft_nm >= 0.0, d.gear_efficiency, 1.0 / d.gear_efficiency)).sum(1)
    return Run(
        hil.result.energy_kj, hil.result.max_speed_error_kmh, kept, limits, injector.first_effect.get(0), setpoint_nm,
        trace.battery_energy_kj() if fault_free else None, speed_ms if fault_free else None, hil.dtc_image,
        np.asarray(trace.demand_nm, dtype=np.float64), wheel_nm,
    )  # fmt: skip


def _python_model(params: Params, lm: LossMap) -> VcuBuild:
    """The firmware's Python model with the vehicle's calibration."""
    return VcuBuild("fixed", calibration_for(params, "paper", lm))


def window_end(cycle: Cycle, fault: Fault) -> int:
    """The step from which a scenario's run may end: after the fault's steps and the settling time."""
    return min(fault.end_step + SETTLE_STEPS, cycle.steps(DT_S))


def judge(scenario: Scenario, run: Run, baseline: Run, secured: bool = False) -> dict[str, Any]:
    """The scenario's verdict; `run` covers the whole cycle or a window of it, `baseline` the whole cycle;
    `secured`: on the CAN FD bus with SecOC (the DTCs a fault must set there)."""
    f = scenario.fault
    rec = run.recorder
    lo = rec.first_step
    hi = lo + len(rec.mode)
    faulty = (rec.flags & ~FLT_BRAKE_OVERRIDE != 0) | (rec.mode != NORMAL)
    onset = run.first_effect if run.first_effect is not None else f.start_step
    after = np.flatnonzero(faulty[onset - lo :])
    detected = after.size > 0
    detection_ms = float((after[0] + 1) * TICK_MS) if detected else None  # the onset's own step: 10 ms
    reaction = MODES[int(rec.mode[f.start_step - lo :].max())] if detected else "none"
    still = np.flatnonzero(faulty[f.end_step - lo :])
    if not detected:
        recovery_ms = None
    elif still.size == 0:
        recovery_ms = 0.0
    elif still[-1] + f.end_step == hi - 1:
        recovery_ms = None  # faulty to the end
    else:
        recovery_ms = float((still[-1] + 1) * TICK_MS)
    error = np.abs(rec.setpoint - baseline.recorder.setpoint[lo:hi]) * run.setpoint_nm
    base_kj = baseline.energy_kj if baseline.energy_to_kj is None or hi == len(baseline.energy_to_kj) else (
        float(baseline.energy_to_kj[hi - 1])
    )  # fmt: skip
    ftti_ms = MATRIX[f.kind][2]
    return {
        "fault": f.kind,
        "target": f.target,
        "seed": scenario.seed,
        "start_s": f.start_step * TICK_MS / 1e3,
        "duration_s": f.steps * TICK_MS / 1e3,
        "detected": detected,
        "detection_ms": detection_ms,
        "ftti_ms": ftti_ms,
        "within_ftti": None if ftti_ms is None or not detected else bool(detection_ms <= ftti_ms),
        "reaction": reaction,
        "recovery_ms": recovery_ms,
        "energy_change_pct": 100.0 * (run.energy_kj - base_kj) / baseline.energy_kj,
        "speed_error_kmh": run.speed_error_kmh,
        "max_torque_error_nm": float(error.max()),
        "limit_violations": violations(run),
        **dtc_verdict.verdict(f.kind, run.dtc_image, baseline.dtc_image, secured),
        **attack_verdict.verdict(f, rec.first_step, run.wheel_nm, run.demand_nm, baseline.wheel_nm),
    }


def violations(run: Run) -> int:
    """Commands beyond the motor's true limits at their step (one count of tolerance), or outside the DBC."""
    setpoint_nm = run.recorder.setpoint * run.setpoint_nm
    motoring, generating = run.limits_nm
    over = setpoint_nm > motoring[:, None] + run.setpoint_nm
    under = setpoint_nm < -generating[:, None] - run.setpoint_nm
    s = VCU_TRQ_CMD_FL.signals[4]
    out_of_range = (run.recorder.setpoint < s.raw_min) | (run.recorder.setpoint > s.raw_max)
    return int(over.sum() + under.sum() + out_of_range.sum())


def _scenario(
    shared: tuple[Cycle, VcuBuild, LossMap, np.ndarray | None, Params, FdBus | None], scenario: Scenario,
    start: Snapshot | None, rejoin_from: int | None,
) -> Run:  # fmt: skip
    """One scenario, as an executor's task (`hil.batch.executor`): the shared part (with the fault-free run's
    speeds) is sent once per worker, the task only names its scenario, snapshot and the step it may end from."""
    cycle, firmware, lm, fault_free_speed_ms, params, fd = shared
    rejoin = None if rejoin_from is None else (rejoin_from, fault_free_speed_ms)
    return run_one(cycle, scenario.fault, scenario.seed, lm, firmware, start, rejoin, params=params, fd=fd)


def campaign(
    cycle: Cycle,
    scenarios: list[Scenario],
    executor: Executor | DaskExecutor | None = None,
    progress: Callable[[], None] | None = None,
    firmware: VcuBuild | None = None,
    windowed: bool = True,
    on_retry: Callable[[Task, str], None] | None = None,
    params: Params = DEFAULT,
    fd: FdBus | None = None,
    done: Mapping[int, dict[str, Any]] | None = None,
    on_result: Callable[[int, dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """The fault-free run first, here (with the scenarios' snapshots), then every scenario from its snapshot
    (or, not `windowed` or on the Cortex-M4 in QEMU, over the whole cycle) on the executor (default: in this
    process); judged here, as each comes back (`on_result(i, verdict)`), and reported in the scenarios' order.
    `fd`: every run on the CAN FD bus (with SecOC when it has keys). `done`: the verdicts of scenarios already
    run, by index (a resumed campaign, `hil.batch.journal`): not run again."""
    lm = default_map(params)
    firmware = firmware or _python_model(params, lm)
    windowed = windowed and firmware.kind != "pil"  # QEMU's state has no snapshot
    snapshots: dict[int, Snapshot] = {}
    starts = {s.fault.start_step for s in scenarios} if windowed else set()
    baseline = run_one(
        cycle, None, 0, lm, firmware, snapshot_steps=starts,
        on_snapshot=lambda snap: snapshots.setdefault(snap.step, snap.lean()), params=params, fd=fd,
    )  # fmt: skip

    def task(s: Scenario) -> Task:  # windowed: from its snapshot to where it may end; else the whole cycle
        return Task(label(s), (s, snapshots[s.fault.start_step], window_end(cycle, s.fault)) if windowed
                    else (s, None, None))  # fmt: skip

    done = done or {}
    results: list[dict[str, Any] | None] = [done.get(i) for i in range(len(scenarios))]
    executor = executor or Executor(1)
    shared = (cycle, firmware, lm, baseline.speed_ms, params, fd)
    secured = fd is not None and fd.keys is not None
    todo = [i for i in range(len(scenarios)) if i not in done]
    for j, run in executor.run(_scenario, shared, [task(scenarios[i]) for i in todo], on_retry):
        i = todo[j]
        results[i] = judge(scenarios[i], run, baseline, secured)
        if on_result is not None:
            on_result(i, results[i])
        if progress is not None:
            progress()
    return {
        "cycle": cycle.name,
        "duration_s": cycle.duration_s,  # the span of the cycle the scenarios ran on (the report states it)
        "seeds": len({s.seed for s in scenarios}),
        "vehicle": {"name": params.name, "sha": params.sha},
        "controller": firmware.kind,
        "bus": "CAN FD with SecOC" if secured else "CAN FD" if fd is not None else "classical CAN",
        "baseline": {"energy_kj": baseline.energy_kj, "limit_violations": violations(baseline),
                     "dtcs": sorted(dtc_verdict.failed(baseline.dtc_image))},
        "results": results,
    }  # fmt: skip
