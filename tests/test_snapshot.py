"""Snapshots of a lockstep HIL run (`hil.bench.snapshot`): restored at step k, the run goes on as the
uninterrupted run from step k on, bit for bit, for the Python firmware and the C application."""

from __future__ import annotations

import pickle
from dataclasses import fields

import numpy as np
import pytest

from firmware_model.calibration import CALIBRATION
from hil.bench.run import run_in_process
from hil.bench.snapshot import SnapshotError, take
from hil.ecu.fixed_controller import VcuBuild
from hil.ecu.pil import PilLogic
from plant.params import DEFAULT, DT_S
from plant.trace import Trace

CYCLE_S = 40.0  # standstill, a launch, driving and slowing to a stop: the start of the Manhattan cycle
STEPS_AT = (0, 1, 1234, 2617, 3999)  # the first steps, launching, slowing down, the last


@pytest.fixture(autouse=True)
def _logs_from_one_epoch(monkeypatch):
    """Every log of this module starts at 1970 (SOURCE_DATE_EPOCH=0): two runs' logs then compare line by line."""
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "0")


@pytest.fixture(scope="module")
def cycle(manhattan):
    return manhattan.truncated(CYCLE_S)


def _firmware(kind: str, vcu_c) -> VcuBuild:
    return VcuBuild(kind, CALIBRATION, vcu_c if kind == "c" else None)


def _run(cycle, loss_map, firmware: VcuBuild | None, log, **kwargs):
    vcu = firmware.make("vdclink") if firmware is not None else None
    kind = firmware.kind if firmware is not None else "restored"
    return run_in_process(cycle, "vdclink", vcu, kind, DEFAULT, loss_map, log_path=log, **kwargs)


def _log_from(path, step: int) -> list[str]:
    """The candump log's lines from step `step` on (lockstep: each frame stamped with its step's time)."""
    lines = path.read_text().splitlines()
    return [line for line in lines if float(line[1 : line.index(")")]) >= step * DT_S - 1e-9]


def _same_trace(a: Trace, b: Trace) -> bool:
    return all(np.array_equal(getattr(a, f.name), getattr(b, f.name)) for f in fields(Trace))


def _bench_timing(hil) -> dict:
    """The timing summary without what the wall clock gives (latency), the virtual bus's own channel name and
    the log's path (its frames compared apart)."""
    return {k: v for k, v in hil.timing.items() if k not in ("latency_ms", "channel", "log")}


@pytest.mark.parametrize("kind", ["fixed", "c"])
def test_a_run_restored_at_step_k_equals_the_uninterrupted_run_from_k_on(kind, cycle, loss_map, vcu_c, tmp_path):
    snapshots = {}
    full = _run(
        cycle, loss_map, _firmware(kind, vcu_c), tmp_path / "full.log",
        snapshot_steps=STEPS_AT, on_snapshot=lambda s: snapshots.setdefault(s.step, s),
    )  # fmt: skip
    assert sorted(snapshots) == list(STEPS_AT)
    for k, snapshot in snapshots.items():
        for again in (1, 2) if k == STEPS_AT[2] else (1,):  # each restore is a copy of its own
            log = tmp_path / f"from-{k}-{again}.log"
            restored = _run(cycle, loss_map, None, log, start=snapshot)
            assert restored.result.energy == full.result.energy, k
            assert restored.result.figures == full.result.figures, k
            assert _same_trace(restored.result.trace, full.result.trace), k  # the traces so far, then the same
            assert _log_from(log, k) == _log_from(tmp_path / "full.log", k), k  # every frame, both ways
            assert _log_from(log, 0) == _log_from(log, k)  # and none before step k
            assert _bench_timing(restored) == _bench_timing(full), k


def test_a_lean_snapshot_runs_a_window_whose_energy_continues_the_uninterrupted_runs(cycle, loss_map, vcu_c):
    snapshots = {}
    full = _run(cycle, loss_map, _firmware("fixed", vcu_c), None, snapshot_steps=[1500],
                on_snapshot=lambda s: snapshots.setdefault(s.step, s))  # fmt: skip
    lean = pickle.loads(pickle.dumps(snapshots[1500].lean()))  # as a worker gets it
    assert len(pickle.dumps(lean)) < len(pickle.dumps(snapshots[1500])) / 5
    window = _run(cycle, loss_map, None, None, start=lean, until_step=2000)
    trace = window.result.trace
    assert trace.time_s[0] == pytest.approx(15.0) and len(trace.time_s) == 500
    assert np.array_equal(trace.soc, full.result.trace.soc[1500:2000])
    # the battery's account carries on from the snapshot's: the uninterrupted run's sum to step 2000, exactly
    energy_to_2000_j = np.cumsum(full.result.trace.battery_power_w * DT_S)[1999]
    assert window.result.energy.battery_terminal == energy_to_2000_j


def test_snapshots_are_refused_outside_lockstep_in_one_thread(cycle, loss_map, vcu_c):
    firmware = _firmware("fixed", vcu_c)
    with pytest.raises(SnapshotError, match="lockstep"):
        _run(cycle, loss_map, firmware, None, clock="realtime", snapshot_steps=[10], on_snapshot=print)
    with pytest.raises(SnapshotError, match="one thread"):
        _run(cycle, loss_map, firmware, None, vcu_thread=True, snapshot_steps=[10], on_snapshot=print)


def test_the_cortex_m4_firmware_in_qemu_has_no_snapshot(cycle, loss_map, vcu_c):
    snapshots = []
    _run(cycle.truncated(1.0), loss_map, _firmware("fixed", vcu_c), None, snapshot_steps=[5],
         on_snapshot=snapshots.append)  # fmt: skip
    plant, port, _ = snapshots[0].restore()
    with pytest.raises(SnapshotError, match="QEMU has no snapshot"):
        take(plant, port, PilLogic.__new__(PilLogic))
