"""Snapshots of a lockstep HIL run: its complete state between two steps, to go on from there.

Taken at the start of step k, before its frames (in lockstep both buses are
empty then: every frame of step k - 1 has been answered and read), a snapshot
holds the plant loop's state (`plant.simulate.PlantState`: driver, vehicle,
battery, energy accounts and the traces so far), the plant's port (the plant
nodes' alive counters, its receiver's E2E state, the inverters' last commands,
the bench's timing so far) and the VCU node's logic with its firmware (the
Python model's state, or the C application's `ecu_t` as bytes,
`hil.ecu.host_c`).  The nodes are kept pickled: every restore is a copy of its
own, and a snapshot goes to another process as it is.

`run_in_process(..., start=snapshot)` goes on from it, and the run restored
at step k equals the uninterrupted run from step k on, bit for bit
(tests/test_snapshot.py).  The Cortex-M4 firmware in QEMU has no snapshot: its
state is the emulator's.
"""

from __future__ import annotations

import pickle
from dataclasses import dataclass, replace
from typing import Any

from hil.bench.plant_port import PlantPort
from hil.bench.timing import Timing
from plant.simulate import PlantState


class SnapshotError(ValueError):
    """A run that cannot be snapshotted (its firmware, its clock); the message says why."""


@dataclass(frozen=True)
class Snapshot:
    step: int  # the step the run goes on with
    plant: PlantState
    nodes: bytes  # pickled (PlantPort without its bus, the VCU node's logic)

    def restore(self) -> tuple[PlantState, PlantPort, Any]:
        """The plant's state, its port and the VCU logic, each a fresh copy."""
        port, logic = pickle.loads(self.nodes)
        return self.plant, port, logic

    def lean(self) -> Snapshot:
        """Without the traces and bench timing so far (the figures so far stay): for a run that reports only
        what follows, such as a fault scenario; small enough to send to a worker."""
        port, logic = pickle.loads(self.nodes)
        port.timing = Timing()
        plant = self.plant._replace(recorder=self.plant.recorder.copy(rows_so_far=False))
        return replace(self, plant=plant, nodes=_dumps(port, logic))


def take(plant: PlantState, port: PlantPort, logic: Any) -> Snapshot:
    """A snapshot of a run at the start of step `plant.k` (copies: the run goes on unchanged)."""
    return Snapshot(plant.k, plant, _dumps(port, logic))


def _dumps(port: PlantPort, logic: Any) -> bytes:
    try:
        return pickle.dumps((port, logic), protocol=pickle.HIGHEST_PROTOCOL)
    except (TypeError, AttributeError, pickle.PicklingError) as exc:
        raise SnapshotError(f"this run cannot be snapshotted: {exc}") from None
