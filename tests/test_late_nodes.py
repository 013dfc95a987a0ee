"""Late and stalled nodes: a node held up on purpose (the `stall` fault, `hil.faults.inject`) past its period or
past its peer's timeout; its misses counted, its frames neither lost nor filed under another step, and a node
silent longer than the timeout reported by the other (exit 3 across processes)."""

from __future__ import annotations

import json
import os
import subprocess
import uuid

import pytest

from firmware_model.calibration import CALIBRATION
from firmware_model.config import VDCLINK
from firmware_model.tx_map import COMMAND_IDS
from firmware_model.vcu import Vcu
from firmware_model.wire_layout import DRIVER_DEMAND
from hil.bench.bus_config import BusConfig
from hil.bench.clock import PeerLostError
from hil.bench.run import run_in_process
from hil.faults.inject import Fault, FaultyBus, Injector
from plant.params import DEFAULT, DT_S
from tests.test_hil_transports import GROUP, _script

pytestmark = pytest.mark.usefixtures("logs_from_one_epoch")  # lockstep logs: the same bytes run after run


def _lockstep(cycle, loss_map, faults=(), log=None, peer_timeout_s=5.0):
    injector = Injector(list(faults), seed=0)
    run = run_in_process(
        cycle, "vdclink", Vcu(CALIBRATION, VDCLINK), "fixed", DEFAULT, loss_map, log_path=log, vcu_thread=True,
        peer_timeout_s=peer_timeout_s, wrap=lambda bus, node: FaultyBus(bus, injector, node),
    )  # fmt: skip
    return run, injector


def test_a_stalled_step_of_either_node_under_the_lockstep_clock_changes_no_frame_and_no_figure(
    manhattan, loss_map, tmp_path
):
    cycle = manhattan.truncated(5.0)
    plain, _ = _lockstep(cycle, loss_map, log=tmp_path / "plain.log")
    stalls = [Fault("stall", 100, 3, "VCU", value=0.15), Fault("stall", 200, 2, "DRIVER", value=0.15)]
    late, injector = _lockstep(cycle, loss_map, stalls, log=tmp_path / "late.log")
    assert injector.first_effect == {0: 100, 1: 200}  # both stalls happened, at their steps
    assert (tmp_path / "late.log").read_bytes() == (tmp_path / "plain.log").read_bytes()
    assert late.result.energy_kj == plain.result.energy_kj
    assert late.timing["deadline_misses"] == 0  # lockstep waits: a slow step is no miss ...
    assert late.timing["latency_ms"]["max"] >= 150.0  # ... but its wait for the acknowledgement is measured


def test_a_vcu_stalled_past_the_peer_timeout_under_the_lockstep_clock_is_lost_at_its_step(manhattan, loss_map):
    with pytest.raises(PeerLostError, match=r"^plant node: no HIL_TICK_ACK for step 120 within 0\.3 s$"):
        _lockstep(manhattan.truncated(3.0), loss_map, [Fault("stall", 120, 1, "VCU", value=1.0)], peer_timeout_s=0.3)


def test_a_plant_stalled_past_the_peer_timeout_under_the_lockstep_clock_is_reported_by_the_vcu(manhattan, loss_map):
    stall = Fault("stall", 120, 1, "DRIVER", value=1.0)
    with pytest.raises(PeerLostError, match=r"^VCU node: no frame from the plant for 0\.3 s$"):
        _lockstep(manhattan.truncated(3.0), loss_map, [stall], peer_timeout_s=0.3)


def test_a_vcu_late_for_some_periods_under_the_real_time_clock_is_counted_and_the_run_goes_on(manhattan, loss_map):
    cycle = manhattan.truncated(5.0)
    # every VCU step from 0.5 s of the bus's clock on (it starts when the bus opens, before the kernels load,
    # however long that takes on a loaded machine) held up 25 ms, once in each step the VCU reaches
    stall = {"fault": "stall", "target": "VCU", "start_s": 0.5, "duration_s": 60.0, "value": 0.025}
    bus = BusConfig("shuttle-faulty", f"late-{uuid.uuid4().hex[:8]}", kwargs={"wrapped_interface": "virtual", **stall})
    run = run_in_process(
        cycle, "vdclink", Vcu(CALIBRATION, VDCLINK), "fixed", DEFAULT, loss_map, bus=bus, clock="realtime",
        vcu_thread=True,
    )  # fmt: skip
    t, arrivals = run.timing, run.samples.arrivals
    assert len(arrivals[DRIVER_DEMAND.frame_id]) == cycle.steps(DT_S)  # the plant ran every step of the cycle
    # a step 25 ms late is past two more deadlines; the plant sees commands more than 11 ms apart
    assert t["vcu_deadline_misses"] >= 2
    assert t["messages"]["VCU_TRQ_CMD_FL"]["late"] >= 1 and t["deadline_misses"] >= 1
    # every command the VCU sent reached the plant and was taken (at most the last step's after the plant's end)
    for fid in COMMAND_IDS:
        assert t["vcu_steps"] - 1 <= len(arrivals[fid]) <= t["vcu_steps"]
    assert not t["frames_rejected"]


def _node(netns, verb: str, stalled: bool, *args: str) -> subprocess.Popen:
    name, port = netns
    env = {**os.environ, "CAN_CONFIG": json.dumps({"port": port})}
    if stalled:  # the node's own frames held up 12 s, from 6 s after it opened its bus (past the handshake)
        target = "VCU" if verb == "ecu" else "DRIVER"
        bus = ["--interface", "shuttle-faulty", "--channel", GROUP, "--bus-kwargs", "wrapped_interface=udp_multicast",
               "fault=stall", f"target={target}", "start_s=6", "duration_s=0.01", "value=12"]  # fmt: skip
    else:
        bus = ["--interface", "udp_multicast", "--channel", GROUP]
    return subprocess.Popen(
        ["ip", "netns", "exec", name, _script(), verb, *bus, "--peer-timeout", "5", *args],  # 5 s: either starts late
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip


def _both(netns, stalled: str) -> tuple[tuple[int, str], tuple[int, str]]:
    """(exit code, stderr) of the ECU and the plant, one of them stalled past the other's timeout."""
    ecu = _node(netns, "ecu", stalled == "ecu", "--quiet")
    plant = _node(netns, "plant", stalled == "plant", "--quiet")  # the whole cycle: still running at 6 s
    try:
        out = [(p.wait(timeout=120), p.communicate()[1]) for p in (ecu, plant)]
    finally:
        for p in (ecu, plant):
            p.kill()
    return out[0], out[1]


def test_an_ecu_stalled_past_the_plants_timeout_makes_the_plant_exit_3_naming_the_step(netns):
    (ecu_rc, ecu_err), (plant_rc, plant_err) = _both(netns, "ecu")
    assert plant_rc == 3, plant_err
    assert plant_err.startswith("shuttle-hil: error: plant node: no HIL_TICK_ACK for step ")
    assert plant_err.rstrip().endswith("within 5.0 s") and len(plant_err.strip().splitlines()) == 1
    assert ecu_rc == 3 and "VCU node: no frame from the plant for 5.0 s" in ecu_err  # the plant is gone


def test_a_plant_stalled_past_the_ecus_timeout_makes_the_ecu_exit_3(netns):
    (ecu_rc, ecu_err), (plant_rc, plant_err) = _both(netns, "plant")
    assert ecu_rc == 3, ecu_err
    assert ecu_err.strip() == "shuttle-hil: error: VCU node: no frame from the plant for 5.0 s"
    assert plant_rc == 3 and "no HIL_TICK_ACK for step" in plant_err  # the ECU is gone when the plant wakes
