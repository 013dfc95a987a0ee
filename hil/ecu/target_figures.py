"""The ECU measured on its target: instructions per 10 ms step over a cycle, stack, flash and RAM.

A lockstep HIL run over the virtual bus with the Cortex-M4 firmware in QEMU as
the VCU (`hil.ecu.pil`).  QEMU's `-icount shift=0` makes SysTick count one per
40 instructions (`INSTRUCTIONS_PER_COUNT`), so a step's instructions are known
to 40, the same on every run and every machine.  What a step costs on silicon
depends on the cycles per instruction: `ASSUMED_CPI` is the figure used to put
the worst step against the budget of 1 % of the period at 168 MHz.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

import numpy as np

from hil.bench.run import run_in_process
from hil.ecu.fixed_controller import VcuBuild, build_vcu
from hil.ecu.pil import INSTRUCTIONS_PER_COUNT, PilVcu
from plant.cycle import Cycle
from plant.maps import LossMap
from plant.params import Params

CLOCK_HZ = 168_000_000  # the planned ECU's Cortex-M4
PERIOD_S = 0.01
BUDGET_FRACTION = 0.01  # the worst step within 1 % of the period: 16,800 cycles
SECOC_BUDGET_FRACTION = 0.05  # with SecOC on the FD bus: within 5 %, 84,000 cycles
# Cortex-M4 (ARM DDI 0439): ALU and multiply 1 cycle, a load 2 (1 when pipelined after another), a taken branch
# 2-4 (pipeline refill), a divide 2-12; integer control code of this kind runs at 1.2-1.5 from zero-wait memory.
# 1.5 takes the upper end, for flash wait states the accelerator does not hide.
ASSUMED_CPI = 1.5
# a tool polling at the bus's full rate: a command and its answer, two 8-byte frames of 135 bits at most
# (hil.bench.busload), every 270 bit times of 500 kbit/s: 18.5 in a 10 ms step
FULL_RATE_COMMANDS_PER_STEP = 500_000 * PERIOD_S / 270


def step_figures(counts: list[int], budget_fraction: float = BUDGET_FRACTION) -> dict[str, Any]:
    """Instructions per step (SysTick counts x 40): mean, p99, max and the step that was worst, and what the
    worst step takes at CLOCK_HZ with ASSUMED_CPI, against `budget_fraction` of the period."""
    instructions = np.asarray(counts, dtype=np.int64) * INSTRUCTIONS_PER_COUNT
    worst = int(instructions.argmax())
    worst_cycles = float(instructions[worst]) * ASSUMED_CPI
    return {
        "steps": int(instructions.size),
        "resolution_instructions": INSTRUCTIONS_PER_COUNT,
        "mean": float(instructions.mean()),
        "p99": float(np.percentile(instructions, 99)),
        "max": int(instructions[worst]),
        "worst_step": worst,
        "assumed_cpi": ASSUMED_CPI,
        "clock_hz": CLOCK_HZ,
        "worst_step_us": worst_cycles / CLOCK_HZ * 1e6,
        "worst_step_pct_of_period": 100.0 * worst_cycles / CLOCK_HZ / PERIOD_S,
        "budget_cycles": int(CLOCK_HZ * PERIOD_S * budget_fraction),
        "within_budget": worst_cycles <= CLOCK_HZ * PERIOD_S * budget_fraction,
    }


def measure(
    cycle: Cycle,
    strategy: str,
    params: Params,
    lm: LossMap,
    soc0: float,
    progress: Callable[[], None] | None = None,
) -> dict[str, Any]:
    """One lockstep HIL run with the PIL VCU: its energy, the firmware's sizes, stack and step figures."""
    firmware = build_vcu("pil", "paper", params, lm)
    vcu: PilVcu = firmware.make(strategy)
    hil = run_in_process(cycle, strategy, vcu, "pil", params, lm, soc0=soc0, progress=progress)
    logic = vcu.logics[-1]
    final = logic.final or {}
    elf = firmware.artefact
    figures = {
        "cycle": cycle.name,
        "strategy": strategy,
        "energy_kj": hil.result.energy_kj,
        "elf": str(elf.elf),
        "flash_bytes": elf.flash_bytes,
        "ram_bytes": elf.ram_bytes,
        "stack_region_bytes": elf.stack_bytes,
        "stack_used_bytes": final.get("stack_used_bytes"),
        "frames_accepted": final.get("accepted"),
        "frames_rejected": final.get("rejected"),
        "instructions_per_step": step_figures(logic.counts),
    }
    figures["xcp"] = _xcp_cost(cycle, strategy, firmware.make(strategy), params, lm, soc0, logic.counts)
    figures["uds"] = _uds_cost(cycle, strategy, firmware, params, lm, soc0, logic.counts)
    figures["secoc"] = _secoc_cost(cycle, strategy, firmware, params, lm, soc0)
    return figures


def _secoc_cost(cycle: Cycle, strategy: str, build: VcuBuild, params: Params, lm: LossMap, soc0: float
                ) -> dict[str, Any]:  # fmt: skip
    """The same cycle on the CAN FD bus, without SecOC and with it (fresh random keys): per step, what SecOC's
    checks added to the frames' receive path (`verify`, SysTick around each ecu_receive, to 40 instructions a
    frame) and what its authenticators added to the rest of the step (`generate`); the step with SecOC against 5 %
    of the period; the SecOC state's RAM (ecu_t's members, from their C types)."""
    import secrets

    from firmware_model.secoc import Verdict
    from firmware_model.wire_layout import MESSAGES, SECOC_SENDERS
    from hil.bench.bus_config import BusConfig

    keys = {sender: secrets.token_bytes(16) for sender in SECOC_SENDERS}
    runs = []
    for secoc_keys in (None, keys):
        vcu = build.make(strategy)
        run_in_process(cycle, strategy, vcu, "pil", params, lm, soc0=soc0, bus=BusConfig(fd=True),
                       secoc_keys=secoc_keys)  # fmt: skip
        logic = vcu.logics[-1]
        n = min(len(logic.counts), len(logic.rx_counts))
        total = np.asarray(logic.counts[:n], dtype=np.int64) * INSTRUCTIONS_PER_COUNT
        rx = np.asarray(logic.rx_counts[:n], dtype=np.int64) * INSTRUCTIONS_PER_COUNT
        runs.append((total, rx, logic))
    (plain, plain_rx, _), (secured, secured_rx, logic) = runs
    n = min(len(plain), len(secured))
    verify = secured_rx[:n] - plain_rx[:n]
    generate = (secured[:n] - secured_rx[:n]) - (plain[:n] - plain_rx[:n])
    final = logic.final or {}
    checked = sum(final.get("secoc", [])) / max(n, 1)
    state_bytes = len(SECOC_SENDERS) * (4 * 44 + 2 * 16) + len(MESSAGES) * (8 + 4) + 4 * len(Verdict) + 4
    return {
        "verify_mean": float(verify.mean()), "verify_max": int(verify.max()),
        "generate_mean": float(generate.mean()), "generate_max": int(generate.max()),
        "frames_verified_per_step": checked, "frames_generated_per_step": 5.0,
        "verdicts": final.get("secoc"), "frames_rejected": final.get("rejected"),
        "with_secoc": step_figures(logic.counts, SECOC_BUDGET_FRACTION),
        "state_ram_bytes": state_bytes,
    }  # fmt: skip


def _tool_run(cycle: Cycle, strategy: str, vcu: PilVcu, params: Params, lm: LossMap, soc0: float, bus,
              tool_at: Callable[[int, float], bool], without: list[int]):
    """A PIL run with a tool acting before every step (`tool_at`): its logic, the steps' instructions, what they
    added to the run `without` (the same inputs, the same path), and the tool's frames' instructions."""
    run_in_process(cycle, strategy, vcu, "pil", params, lm, soc0=soc0, bus=bus, vcu_thread=True, stop_when=tool_at)
    logic = vcu.logics[-1]
    steps = np.asarray(logic.counts[: len(without)], dtype=np.int64) * INSTRUCTIONS_PER_COUNT
    added = steps - np.asarray(without[: len(steps)], dtype=np.int64) * INSTRUCTIONS_PER_COUNT
    return logic, steps, added, np.asarray(logic.command_counts, dtype=np.int64) * INSTRUCTIONS_PER_COUNT


def _xcp_cost(cycle: Cycle, strategy: str, vcu: PilVcu, params: Params, lm: LossMap, soc0: float,
              without: list[int]) -> dict[str, Any] | str:
    """The same run again with a tool on the bus (pyxcp): a DAQ list of `DAQ_LIST`'s measurements on the 10 ms
    event from the first step and a SHORT_UPLOAD before every step; the steps' instructions against the run
    without (the same inputs, the same path: the difference is the DAQ event's), and each command's."""
    try:
        from pyxcp.daq_stim import DaqList, DaqOnlinePolicy
        from pyxcp.master import Master
    except ImportError:
        return "needs pyxcp (pip install 'shuttle-hil[xcp]')"
    import can

    from hil.bench.bus_config import BusConfig
    from hil.ecu.xcp_master import DAQ_LIST, daq_measurements, pyxcp_config

    bus = BusConfig().resolved().own_channel()
    tool = can.Bus(interface=bus.interface, channel=bus.channel)
    class Count(DaqOnlinePolicy):
        def initialize(self) -> None:
            self.samples = 0

        def on_daq_list(self, daq_list, ts0, ts1, payload) -> None:
            self.samples += 1

    policy = Count([DaqList(name="bench", event_num=0, stim=False, enable_timestamps=True,
                            measurements=daq_measurements(DAQ_LIST), priority=0, prescaler=1)],
                   logger=logging.getLogger("pyxcp.daq"))  # fmt: skip
    policy.pid_off = False
    polled = daq_measurements(DAQ_LIST)[0][1]
    steps = cycle.steps(PERIOD_S)
    try:
        with Master("can", config=pyxcp_config(), policy=policy, transport_layer_interface=tool) as x:

            def tool_at(k: int, _speed: float) -> bool:
                if k == 0:
                    x.connect()
                    x.cond_unlock("daq")
                    policy.setup()
                    policy.start()
                x.shortUpload(4, polled)
                if k == steps - 1:
                    policy.stop()
                    x.disconnect()
                return False

            logic, _, added, commands = _tool_run(cycle, strategy, vcu, params, lm, soc0, bus, tool_at, without)
    finally:
        tool.shutdown()
    return {
        "daq_measurements": len(DAQ_LIST),
        "daq_samples": policy.samples,
        "daq_added_mean": float(added.mean()),
        "daq_added_max": int(added.max()),
        "with_daq": step_figures(logic.counts),
        "commands": int(commands.size),
        "command_mean": float(commands.mean()) if commands.size else 0.0,
        "command_max": int(commands.max()) if commands.size else 0,
        "commands_per_step_at_full_bus_rate": FULL_RATE_COMMANDS_PER_STEP,
    }


def _uds_cost(cycle: Cycle, strategy: str, build: VcuBuild, params: Params, lm: LossMap, soc0: float,
              without: list[int]) -> dict[str, Any] | str:
    """The same run again with a workshop tester on the bus (udsoncan over can-isotp) reading every DTC
    (ReadDTCInformation 0x02, mask 0xFF: the longest regular answer) before every step: the steps' instructions
    against the run without, and each of the tester's frames' (its request, its flow control)."""
    try:
        from udsoncan.client import Client
        from udsoncan.connections import PythonIsoTpConnection
    except ImportError:
        return "needs udsoncan and can-isotp (pip install 'shuttle-hil[test]')"
    import can
    import isotp

    from dbc import transport_ids
    from hil.bench.bus_config import BusConfig
    from hil.ecu.diag_description import description
    from hil.ecu.uds_client import client_config

    bus = BusConfig().resolved().own_channel()
    tool = can.Bus(interface=bus.interface, channel=bus.channel)
    _, request, response = transport_ids("ISOTP")
    address = isotp.Address(isotp.AddressingMode.Normal_11bits, txid=request, rxid=response)
    conn = PythonIsoTpConnection(isotp.CanStack(tool, address=address, params={"tx_padding": 0xCC}))
    answers = []
    vcu = build.make(strategy)
    try:
        with Client(conn, config=client_config(description(build.cal))) as client:

            def tester_at(k: int, _speed: float) -> bool:
                answers.append(len(client.get_dtc_by_status_mask(0xFF).service_data.dtcs))
                return False

            logic, with_tester, added, frames = _tool_run(cycle, strategy, vcu, params, lm, soc0, bus, tester_at,
                                                          without)  # fmt: skip
    finally:
        tool.shutdown()
    per_step = frames.size / max(len(answers), 1)
    return {
        "requests": len(answers),
        "dtcs_per_answer_max": max(answers, default=0),
        "step_added_mean": float(added.mean()),
        "step_added_max": int(added.max()),
        "with_tester": step_figures(logic.counts),
        "tester_frames": int(frames.size),
        "tester_frames_per_step": per_step,
        "frame_mean": float(frames.mean()) if frames.size else 0.0,
        "frame_max": int(frames.max()) if frames.size else 0,
        "worst_10ms": int(with_tester.max() + per_step * (frames.max() if frames.size else 0)),
    }
