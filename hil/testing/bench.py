"""The bench as a Python API with keyword arguments: a plant, a VCU and a bus, run in one process.

    from hil.testing.bench import Bench
    bench = Bench()                                    # python-can's configuration, else the virtual bus
    run = bench.run(duration_s=20, strategy="vdclink", controller="c")
    assert run.result.max_speed_error_kmh < 2.0
    faulty = bench.run(duration_s=20, faults=[bench.fault("loss", target="BMS_STATUS", start_s=5, duration_s=1)])

`run` returns a `hil.bench.run.HilResult`: `.result` (energies, figures, traces: `plant.simulate.SimResult`),
`.timing` (the bench's timing summary, as `compare --json` prints it).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hil.bench.bus_config import BusConfig
from hil.bench.run import HilResult, run_in_process
from hil.ecu.fixed_controller import make_vcu
from hil.faults.inject import Fault, FaultyBus, Injector
from plant import wire_fit
from plant.cycle import Cycle, load_file, load_shipped
from plant.maps import LossMap, default_map
from plant.params import DEFAULT, Params


class Bench:
    """One bench: the parameters, their loss map (built once) and the bus every run opens."""

    def __init__(self, *, bus: BusConfig | None = None, params: Params = DEFAULT):
        """`bus`: default python-can's configuration, else the in-process virtual bus; `params`: the vehicle
        (`plant.vehicle_file.load(...).params`). The C VCU and the firmware come from their caches."""
        self.bus = bus or BusConfig()
        self.params = params
        self.loss_map: LossMap = default_map(params)

    def cycle(self, name: str = "manhattan", *, file: Path | None = None, duration_s: float | None = None) -> Cycle:
        """A shipped cycle (or a CSV `time_s,speed_kmh` file), cut to its first `duration_s` seconds."""
        cycle = load_file(file) if file is not None else load_shipped(name)
        return cycle.truncated(duration_s)

    @staticmethod
    def fault(
        kind: str, *, target: str = "all", start_s: float = 0.0, duration_s: float = 1.0, **options: Any
    ) -> Fault:
        """A fault of the campaign (`hil.faults.inject`), timed in seconds of the cycle."""
        return Fault.timed(kind, start_s, duration_s, target, **options)

    def run(
        self,
        *,
        cycle: Cycle | str = "manhattan",
        duration_s: float | None = None,
        strategy: str = "vdclink",
        controller: str = "fixed",
        idle_loss: str = "paper",
        soc0: float = 0.20,
        aux_w: float | None = None,
        clock: str = "lockstep",
        faults: Sequence[Fault] = (),
        seed: int = 0,
        log_path: Path | None = None,
        keep_trace: bool = True,
    ) -> HilResult:
        """One HIL run: the plant and a VCU (`controller` "fixed": the Python firmware; "c": the C built for
        this machine; "pil": the Cortex-M4 firmware in QEMU) on the bench's bus, with `faults` injected on both
        nodes' transmit sides (random choices from `seed`)."""
        c = self.cycle(cycle, duration_s=duration_s) if isinstance(cycle, str) else cycle.truncated(duration_s)
        vcu = make_vcu(controller, strategy, idle_loss, self.params, self.loss_map)
        wrap = None
        if faults:
            injector = Injector(list(faults), seed, scales=wire_fit.scales(self.params, self.loss_map))

            def wrap(bus, node: str) -> FaultyBus:
                return FaultyBus(bus, injector, node)

        return run_in_process(
            c, strategy, vcu, controller, self.params, self.loss_map, idle_loss=idle_loss, soc0=soc0, aux_w=aux_w,
            bus=self.bus, clock=clock, log_path=log_path, wrap=wrap, keep_trace=keep_trace,
        )  # fmt: skip
