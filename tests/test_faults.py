"""Fault injection on real frames, and the campaign's verdicts on short runs."""

from __future__ import annotations

import json

import can
import pytest

from firmware_model.wire_codec import CODECS
from firmware_model.wire_layout import BMS_STATUS, DRIVER_DEMAND, INV_FL_STATUS, MESSAGES, VCU_TRQ_CMD_FL
from firmware_model.wire_rx import Rejection, WireReceiver
from hil.batch.executor import Executor
from hil.bench.clock import TICK, TICK_ACK
from hil.bench.frames import Transmitter, scale
from hil.cli.main import EXIT_BAD_INPUT, main
from hil.faults import campaign
from hil.faults.inject import BUS_OFF_RECOVERY_STEPS, Fault, FaultyBus, Injector, _arbitration_winners
from tests.once import computed_once


def _frames(layout, payload, n):
    tx = Transmitter(layout)
    return [tx.frame(payload) for _ in range(n)]


def _verdicts(frames_per_step):
    rx = WireReceiver()
    out = []
    for frames in frames_per_step:
        for msg in frames:
            got = rx.receive(msg.arbitration_id, bytes(msg.data), msg.is_extended_id)
            out.append("ok" if got is not None else rx.last_rejection.name)
    return out


def _through(fault, layout, payload, steps=6):
    inj = Injector([fault], seed=1)
    return [inj.outgoing(msg, step) for step, msg in enumerate(_frames(layout, payload, steps))], inj


INV_PAYLOAD = [2, 0, 4000, 1000, 500]


def test_a_flipped_bit_is_caught_by_the_crc_in_every_frame():
    out, _ = _through(Fault("bit_flip", 2, 3, "INV_FL_STATUS"), INV_FL_STATUS, INV_PAYLOAD)
    assert _verdicts(out) == ["ok", "ok", "BAD_CRC", "BAD_CRC", "BAD_CRC", "COUNTER_JUMP"]


def test_a_frozen_counter_is_seen_as_repeats_and_a_short_frame_as_a_wrong_length():
    out, _ = _through(Fault("stale", 2, 3, "INV_FL_STATUS"), INV_FL_STATUS, INV_PAYLOAD)
    assert _verdicts(out) == ["ok", "ok", "ok", "COUNTER_REPEAT", "COUNTER_REPEAT", "COUNTER_JUMP"]
    out, _ = _through(Fault("wrong_dlc", 1, 1, "INV_FL_STATUS"), INV_FL_STATUS, INV_PAYLOAD)
    assert _verdicts(out)[1] == Rejection.WRONG_DLC.name


def test_duplicates_are_rejected_as_repeats_and_lost_frames_leave_the_counter_to_jump():
    out, _ = _through(Fault("duplicate", 1, 1, "INV_FL_STATUS"), INV_FL_STATUS, INV_PAYLOAD, 3)
    assert _verdicts(out) == ["ok", "ok", "COUNTER_REPEAT", "ok"]
    out, _ = _through(Fault("loss_burst", 1, 2, "all"), INV_FL_STATUS, INV_PAYLOAD, 4)
    assert [len(f) for f in out] == [1, 0, 0, 1] and _verdicts(out) == ["ok", "COUNTER_JUMP"]


def test_a_delayed_frame_is_released_after_newer_ones_and_rejected():
    inj = Injector([Fault("delay", 1, 1, "INV_FL_STATUS", rate=1.0, delay_steps=2)], seed=1)
    frames = _frames(INV_FL_STATUS, INV_PAYLOAD, 4)
    steps = [inj.outgoing(frames[0], 0), inj.outgoing(frames[1], 1), inj.outgoing(frames[2], 2)]
    assert inj.release(3, vcu=True) == []  # a plant frame goes out on the plant's side only
    steps.append([*inj.outgoing(frames[3], 3), *inj.release(3, vcu=False)])
    assert [len(s) for s in steps] == [1, 0, 1, 2]
    assert _verdicts(steps) == ["ok", "ok", "ok", "COUNTER_JUMP"]  # counter 1 after 3: out of sequence
    assert inj.first_effect == {0: 3}  # the fault's effect starts when its frame arrives out of order


def test_frames_all_held_back_arrive_late_in_order_which_no_receiver_can_see():
    """Every frame of steps 0-3 held 2 steps: they arrive 2 steps late, in sequence, and are accepted as fresh
    (E2E Profile 1 has a counter, no time); the fault has no effect a receiver can see until one is
    overtaken (the VCU corrects a late V_dc for the current's rise instead, tests/test_vcu_oracle.py)."""
    inj = Injector([Fault("delay", 0, 4, "INV_FL_STATUS", rate=1.0, delay_steps=2)], seed=1)
    frames = _frames(INV_FL_STATUS, INV_PAYLOAD, 4)
    steps = [[*inj.outgoing(frames[k], k), *inj.release(k, vcu=False)] for k in range(4)]
    steps += [inj.release(k, vcu=False) for k in (4, 5)]
    assert [len(s) for s in steps] == [0, 0, 1, 1, 1, 1]
    assert _verdicts(steps) == ["ok"] * 4
    assert inj.first_effect == {}


def test_a_node_in_bus_off_is_silent_for_its_recovery_too_and_other_nodes_are_not():
    fault = Fault("bus_off", 0, 2, "INV_FL")
    assert fault.end_step == 2 + BUS_OFF_RECOVERY_STEPS
    inj = Injector([fault], seed=1)
    inv, bms = _frames(INV_FL_STATUS, INV_PAYLOAD, 1)[0], _frames(BMS_STATUS, [0] * 4 + [8000, 0, 2000], 1)[0]
    assert [len(inj.outgoing(inv, s)) for s in range(4)] == [0, 0, 0, 1]
    assert len(inj.outgoing(bms, 0)) == 1


def test_a_babbling_node_leaves_the_bus_to_the_highest_priorities_that_fit():
    winners = _arbitration_winners(0.9, fd=False)
    assert VCU_TRQ_CMD_FL.frame_id in winners and INV_FL_STATUS.frame_id not in winners
    assert winners == frozenset(sorted(MESSAGES)[: len(winners)])  # a prefix in ID order
    assert _arbitration_winners(0.0, fd=False) >= {fid for fid in MESSAGES if fid < 0x7F0}


def test_a_lying_sensor_sends_well_formed_frames_with_the_lie_inside_the_range():
    drift = Fault("speed_drift", 0, 100, "INV_FL_STATUS", value=200.0)
    out, _ = _through(drift, INV_FL_STATUS, INV_PAYLOAD, 5)
    assert _verdicts(out) == ["ok"] * 5
    speeds = [CODECS[INV_FL_STATUS.frame_id].unpack(bytes(f[0].data))[4] for f in out]
    per_step_raw = 200.0 * 0.01 / scale(INV_FL_STATUS, "Inv_MotorSpeed")
    assert speeds == [4000 + round(k * per_step_raw) for k in range(5)]
    high = Fault("vdc_high", 0, 10, "BMS_STATUS", value=10.0)
    out, _ = _through(high, BMS_STATUS, [0, 0, 0, 0, 8000, 0, 2000], 2)
    assert _verdicts(out) == ["ok", "ok"] and CODECS[BMS_STATUS.frame_id].unpack(bytes(out[1][0].data))[6] == 9000


def test_faults_touch_only_their_target_and_never_the_bench_tick():
    inj = Injector([Fault("loss_burst", 0, 10, "DRIVER_DEMAND")], seed=1)
    drv = _frames(DRIVER_DEMAND, [1, 1, 100, 0], 1)[0]
    inv = _frames(INV_FL_STATUS, INV_PAYLOAD, 1)[0]
    tick = can.Message(arbitration_id=0x7F0, is_extended_id=False, data=bytes(5))
    assert inj.outgoing(drv, 0) == [] and inj.outgoing(inv, 0) == [inv]
    assert Fault("loss_burst", 0, 10, "all").hits(0x7F0) is False and inj.outgoing(tick, 0) == [tick]


@pytest.mark.parametrize(
    "bad",
    [{"kind": "melt"}, {"target": "INV_XX"}, {"steps": 0}, {"rate": 1.5}, {"kind": "bus_off", "target": "BMS_STATUS"},
     {"kind": "stall", "target": "VCU"}, {"kind": "stall", "target": "VCU", "value": float("nan")},
     {"kind": "stall", "target": "all", "value": 0.1}],
    ids=["kind", "target", "steps", "rate", "bus_off_of_a_message", "stall_of_no_time", "stall_nan", "stall_of_all"],
)
def test_a_malformed_fault_is_refused_with_its_reason(bad):
    spec = {"kind": "loss", "start_step": 0, "steps": 5, "target": "all"} | bad
    with pytest.raises(ValueError, match=r"fault|unknown"):
        Fault(**spec)


SHORT_KINDS = ("loss_burst", "bit_flip", "stale", "babbling", "bus_off", "delay", "speed_drift", "vdc_high")


@pytest.fixture(scope="module")
def short_campaign(manhattan, tmp_path_factory):
    cycle = manhattan.truncated(45)
    matrix = campaign.matrix(cycle, 1, SHORT_KINDS)
    return computed_once(tmp_path_factory, "short_campaign", lambda: campaign.campaign(cycle, matrix, Executor(2)))


def test_scenarios_run_from_snapshots_give_the_verdicts_and_energies_of_whole_cycle_runs(manhattan, short_campaign):
    """Each scenario of the campaign runs from the fault-free run's snapshot at its start until it is back on
    the fault-free trajectory; the first campaign ran every scenario from t = 0 to the cycle's end."""
    cycle = manhattan.truncated(45)
    kinds = ("bit_flip", "stale", "bus_off", "delay")  # a CRC, a timeout to SAFE, a silent node, frames held back
    whole = campaign.campaign(cycle, campaign.matrix(cycle, 1, kinds), Executor(2), windowed=False)
    windowed = {r["fault"]: r for r in short_campaign["results"]}
    assert whole["baseline"] == short_campaign["baseline"]
    for row in whole["results"]:
        from_snapshot = windowed[row["fault"]]
        assert {k: v for k, v in from_snapshot.items() if k != "energy_change_pct"} == {
            k: v for k, v in row.items() if k != "energy_change_pct"
        }
        # the rest of the cycle, not run, costs what it costs without the fault: to 0.005 % of this cycle's
        # energy (a fault changes it by up to 3 %; measured: 0.002 % at most)
        assert from_snapshot["energy_change_pct"] == pytest.approx(row["energy_change_pct"], abs=0.005)


def test_the_campaign_detects_each_detectable_fault_within_its_ftti_and_recovers(short_campaign):
    rows = {r["fault"]: r for r in short_campaign["results"]}
    for kind, row in rows.items():
        if campaign.MATRIX[kind][2] is None:
            continue
        assert row["detected"] and row["within_ftti"], row
        assert row["recovery_ms"] is not None and row["recovery_ms"] <= 400.0, row
    assert rows["stale"]["reaction"] == "safe" and rows["bus_off"]["reaction"] == "degraded"
    assert rows["vdc_high"]["reaction"] == "degraded"  # V_dc against the BMS's own SOC and current


def test_each_fault_sets_the_dtc_its_monitor_reports_and_the_fault_free_run_none(short_campaign):
    from hil.faults.dtc_verdict import EXPECTED_DTC

    rows = {r["fault"]: r for r in short_campaign["results"]}
    for kind, row in rows.items():
        assert row["dtc_expected"] == EXPECTED_DTC[kind]
        assert row["dtc_ok"] is (None if EXPECTED_DTC[kind] is None else True), row
    assert rows["speed_drift"]["dtcs"] == ["P0500-64"] and rows["vdc_high"]["dtcs"] == ["P0A1F-64"]
    assert rows["bus_off"]["dtcs"] == ["U029C-00"]  # the rear-left inverter: drive motor control module C
    assert short_campaign["baseline"]["dtcs"] == []


def test_no_fault_of_the_campaign_drives_a_torque_command_beyond_the_motors_true_limits(short_campaign):
    assert short_campaign["baseline"]["limit_violations"] == 0
    assert [r["limit_violations"] for r in short_campaign["results"]] == [0] * len(short_campaign["results"])


def test_faults_command_prints_json_rows_with_the_issues_fields_and_refuses_an_unknown_fault(capsys):
    assert main(["faults", "--duration", "40", "--seeds", "1", "--faults", "bit_flip", "--workers", "1", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    keys = {"fault", "seed", "detected", "detection_ms", "reaction", "recovery_ms", "energy_change_pct"}
    assert keys | {"max_torque_error_nm", "limit_violations"} <= set(report["results"][0])
    assert main(["faults", "--faults", "melt"]) == EXIT_BAD_INPUT
    assert "unknown fault 'melt'" in capsys.readouterr().err


def test_delayed_vcu_commands_go_out_on_the_vcus_bus_before_its_acknowledgement():
    channel = "test-faults-delay"
    plant_side, vcu_side = can.Bus(interface="virtual", channel=channel), can.Bus(interface="virtual", channel=channel)
    try:
        inj = Injector([Fault("delay", 0, 1, "VCU_TRQ_CMD_FL", rate=1.0, delay_steps=2)], seed=1)
        plant, vcu = FaultyBus(plant_side, inj, "plant"), FaultyBus(vcu_side, inj, "vcu")
        cmd = _frames(VCU_TRQ_CMD_FL, [1, 1, 500], 1)[0]
        ack = Transmitter(TICK_ACK)
        heard = []
        for k in range(3):
            plant.send(Transmitter(TICK).frame([k]))
            if k == 0:
                vcu.send(cmd)  # held: due at step 2
            vcu.send(ack.frame([k]))
            while (msg := plant_side.recv(0.0)) is not None:
                heard.append((k, msg.arbitration_id))
        assert heard == [
            (0, TICK_ACK.frame_id),
            (1, TICK_ACK.frame_id),
            (2, cmd.arbitration_id),
            (2, TICK_ACK.frame_id),
        ]
    finally:
        plant_side.shutdown()
        vcu_side.shutdown()
