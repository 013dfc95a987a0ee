"""The campaign's attacks (hil/faults/attacks.py): what the hostile node sends (E2E by autosar-e2e, the freshness
it carries), faults on the FD bus's frames, and the attack campaign's verdicts with SecOC and without it."""

from __future__ import annotations

import e2e as oracle
import pytest

from firmware_model import secoc
from firmware_model.secoc_port import FdBus, SecocPort
from firmware_model.wire_codec import CODECS
from firmware_model.wire_layout import BMS_LIMITS, DRIVER_DEMAND, INV_FL_STATUS, MESSAGES
from hil.batch.executor import Executor
from hil.bench.frames import Transmitter, frame
from hil.faults import campaign
from hil.faults.attacks import ATTACKS, JUMP, REPLAY_AGE_STEPS
from hil.faults.inject import Fault, Injector, _arbitration_winners
from tests.once import computed_once
from tests.vcu_inputs import PLANT_SENDERS, TEST_KEYS

DEMAND = [1, 1, 8000, 0]  # DRIVE, ready, 2000 Nm, no brake


def _genuine(layout, steps: int, fd: bool):
    """A sender's frames, one a step: classical, or FD with SecOC under the test keys."""
    tx, port = Transmitter(layout), SecocPort(TEST_KEYS, PLANT_SENDERS)
    payloads = {DRIVER_DEMAND.name: DEMAND, BMS_LIMITS.name: [5000, 5000, 100, 100]}
    payload = payloads.get(layout.name, [2, 0, 4000, 1000, 500])
    out = []
    for _ in range(steps):
        msg = tx.frame(payload)
        out.append(frame(msg.arbitration_id, port.protect(msg.arbitration_id, msg.data), fd=True, brs=True) if fd
                   else msg)  # fmt: skip
    return out


def _attack(kind: str, layout, fd: bool, steps: int = 200):
    inj = Injector([Fault(kind, 0, steps, layout.name)], seed=3)
    sent = []
    for step, msg in enumerate(_genuine(layout, steps, fd)):
        inj.outgoing(msg, step)
        sent.append((msg, inj.attack(step)))
    return sent


@pytest.mark.parametrize("fd", [False, True])
@pytest.mark.parametrize(("kind", "layout"), [("forged_demand", DRIVER_DEMAND), ("forged_limit", BMS_LIMITS)])
def test_a_forgery_has_a_right_e2e_crc_the_next_counter_and_the_top_value(kind, layout, fd):
    for genuine, (forged,) in _attack(kind, layout, fd, 20):
        pdu = bytearray(bytes(forged.data)[: layout.dlc])
        assert oracle.p01.e2e_p01_check(pdu, layout.data_id)  # autosar-e2e: a CRC a receiver accepts
        assert pdu[1] & 0x0F == ((bytes(genuine.data)[1] & 0x0F) + 1) % 15
        raw = CODECS[layout.frame_id].unpack(bytes(pdu))
        assert raw[4 if layout is DRIVER_DEMAND else 2] == layout.signals[4 if layout is DRIVER_DEMAND else 2].raw_max
        assert forged.is_fd == fd
        if fd:  # the next freshness value, an authenticator the node could not make
            assert secoc.carried(bytes(forged.data)) == secoc.carried(bytes(genuine.data)) + 1
            receiver = secoc.Receiver(TEST_KEYS[layout.sender], layout.secoc_data_id)
            receiver.freshness = secoc.carried(bytes(genuine.data))
            assert receiver.verify(bytes(forged.data)) == secoc.Verdict.MAC_FAILED


def test_a_replay_is_the_authentic_frame_of_149_steps_ago_whose_counter_is_due_next():
    sent = _attack("replay", DRIVER_DEMAND, True, 300)
    assert all(not attack for _, attack in sent[:REPLAY_AGE_STEPS])
    for k in range(REPLAY_AGE_STEPS, 300):
        (replayed,) = sent[k][1]
        assert replayed.data == sent[k - REPLAY_AGE_STEPS][0].data  # as it was recorded
        assert replayed.data[1] & 0x0F == ((sent[k][0].data[1] & 0x0F) + 1) % 15


def test_a_freshness_jump_carries_a_value_past_the_window():
    for genuine, (jumped,) in _attack("freshness_jump", DRIVER_DEMAND, True, 5):
        assert secoc.carried(bytes(jumped.data)) == (secoc.carried(bytes(genuine.data)) + JUMP) % secoc.CARRIED
        assert JUMP > secoc.WINDOW


def test_on_the_fd_bus_a_fault_keeps_the_frames_fd_and_a_short_frame_is_the_next_fd_length():
    genuine = _genuine(INV_FL_STATUS, 1, True)[0]
    short = Injector([Fault("wrong_dlc", 0, 1, "INV_FL_STATUS")], seed=1, fd=FdBus(TEST_KEYS)).outgoing(genuine, 0)
    flipped = Injector([Fault("bit_flip", 0, 1, "INV_FL_STATUS")], seed=1, fd=FdBus(TEST_KEYS)).outgoing(genuine, 0)
    assert [(len(m.data), m.is_fd, m.bitrate_switch) for m in short + flipped] == [(16, True, True), (20, True, True)]


def test_a_stale_sender_on_the_secoc_bus_still_authenticates_its_frozen_frames():
    frames = _genuine(DRIVER_DEMAND, 4, True)
    inj = Injector([Fault("stale", 1, 3, "DRIVER_DEMAND")], seed=1, fd=FdBus(TEST_KEYS))
    receiver = secoc.Receiver(TEST_KEYS["DRIVER"], DRIVER_DEMAND.secoc_data_id)
    out = [m for step, msg in enumerate(frames) for m in inj.outgoing(msg, step)]
    assert [receiver.verify(bytes(m.data)) for m in out] == [secoc.Verdict.AUTHENTIC] * 4
    assert len({bytes(m.data)[1] & 0x0F for m in out[1:]}) == 1  # the counter frozen, the frames authentic


def test_a_flood_on_the_fd_bus_leaves_more_messages_through_than_on_the_classical():
    classical, fd = _arbitration_winners(0.8, fd=False), _arbitration_winners(0.8, fd=True)
    assert classical < fd and fd == frozenset(sorted(MESSAGES)[: len(fd)])


@pytest.fixture(scope="module")
def attack_campaigns(manhattan, tmp_path_factory):
    """Every attack once over 90 s of the cycle, with SecOC and on the classical bus."""
    cycle = manhattan.truncated(90)
    scenarios = campaign.matrix(cycle, 1, ATTACKS)

    def both():
        return {bus: campaign.campaign(cycle, scenarios, Executor(2), fd=fd)
                for bus, fd in (("secoc", FdBus(TEST_KEYS)), ("classical", None))}  # fmt: skip

    return computed_once(tmp_path_factory, "attack_campaigns", both)


def test_with_secoc_every_attack_is_detected_sets_its_dtc_and_gets_no_torque_past_the_demand(attack_campaigns):
    report = attack_campaigns["secoc"]
    assert report["bus"] == "CAN FD with SecOC" and report["baseline"]["limit_violations"] == 0
    for row in report["results"]:
        assert row["detected"] and row["dtc_ok"], row
        assert row["beyond_authentic"] == 0 and row["limit_violations"] == 0, row
        if row["fault"] in ("forged_demand", "forged_limit", "replay", "freshness_jump"):
            assert row["max_torque_error_nm"] == 0.0 and row["reaction"] == "none"  # refused, the run unchanged


def test_without_secoc_the_forged_demand_gets_through_within_the_motors_limits(attack_campaigns):
    rows = {r["fault"]: r for r in attack_campaigns["classical"]["results"]}
    assert attack_campaigns["classical"]["bus"] == "classical CAN"
    for kind in ("forged_demand", "freshness_jump"):  # the finding: the forger commands the traction torque
        assert rows[kind]["beyond_authentic"] > 100 and rows[kind]["energy_change_pct"] > 1.0
    assert rows["replay"]["beyond_authentic"] > 0  # an old demand, its E2E counter right
    assert not rows["wrong_key"]["detected"]  # no key is checked
    assert all(r["limit_violations"] == 0 for r in rows.values())  # the motors' limits hold whatever came in


def test_the_campaigns_table_and_report_give_the_attacks_a_part_of_their_own(attack_campaigns):
    from hil.report import campaign_table
    from hil.report.page import _faults_table

    secured, classical = attack_campaigns["secoc"], attack_campaigns["classical"]
    text = campaign_table.table(secured)
    assert "attacks (a hostile node without the keys; CAN FD with SecOC):" in text
    assert text.splitlines()[-1] == "attacks: 6 of 6 got no torque command past the authentic demand's"
    assert campaign_table.footer(classical)[-1].startswith("attacks: 3 of 6 got no torque command past")
    html = _faults_table(campaign_table.attacks_of(classical))
    assert "steps past the authentic demand" in html and "forged_demand" in html
