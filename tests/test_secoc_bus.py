"""The CAN FD bus with SecOC through whole runs and nodes: transparent to the physics, every secured frame on the
log authentic under the senders' keys (checked here with `cryptography` from the documented layout), a VCU that
holds a wrong key refusing what it cannot verify, and the finding: without SecOC a forged demand commands torque."""

from __future__ import annotations

import copy

import can
import pytest
from cryptography.hazmat.primitives import cmac
from cryptography.hazmat.primitives.ciphers import algorithms
from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_model.calibration import CALIBRATION
from firmware_model.config import FLT_AUTH, FLT_DRIVER_STALE, NORMAL, SAFE, VDCLINK
from firmware_model.secoc import FD_LENGTHS
from firmware_model.secoc_port import SECURED_IDS, FdBus, SecocPort
from firmware_model.vcu import Vcu
from firmware_model.wire_codec import CODECS
from firmware_model.wire_layout import DRIVER_DEMAND, MESSAGES, VCU_STATUS
from firmware_model.wire_rx import Rejection
from hil.bench.bus_config import BusConfig
from hil.bench.run import run_in_process
from hil.bench.vcu_node import VcuLogic
from hil.ecu.host_c import CVcu
from plant.params import DEFAULT
from tests.vcu_inputs import HEALTHY, PLANT_SENDERS, TEST_KEYS, PlantFrames, lockstep, lockstep_frames

SECONDS = 30.0
FD = BusConfig(fd=True)


pytestmark = pytest.mark.usefixtures("logs_from_one_epoch")


@pytest.fixture(scope="module")
def segment(manhattan):
    return manhattan.truncated(SECONDS)


@pytest.mark.parametrize("controller", ["fixed", "c"])
def test_the_fd_bus_with_secoc_drives_as_the_classical_bus(segment, loss_map, vcu_c, controller):
    def vcu():
        return Vcu(CALIBRATION, VDCLINK) if controller == "fixed" else CVcu(vcu_c, VDCLINK)

    classical = run_in_process(segment, "vdclink", vcu(), controller, DEFAULT, loss_map)
    secured = run_in_process(segment, "vdclink", vcu(), controller, DEFAULT, loss_map, bus=FD, secoc_keys=TEST_KEYS)
    assert secured.result.distance_km > 0.05
    assert secured.result.energy_kj == classical.result.energy_kj  # SecOC carries the same bytes
    assert secured.timing["frames_sent"] == classical.timing["frames_sent"]
    assert secured.timing["frames_rejected"] == {} and secured.timing["fd"] is True


def test_every_secured_frame_on_the_log_is_fd_and_authentic_under_its_senders_key(segment, loss_map, tmp_path):
    log = tmp_path / "fd.blf"
    run_in_process(segment.truncated(5.0), "vdclink", Vcu(CALIBRATION, VDCLINK), "fixed", DEFAULT, loss_map, bus=FD,
                   secoc_keys=TEST_KEYS, log_path=log)  # fmt: skip
    freshness: dict[int, int] = {}  # the plant logs each frame once: its own as sent, the VCU's as received
    checked = 0
    for msg in can.LogReader(str(log)):
        fid = msg.arbitration_id
        if fid not in SECURED_IDS:
            assert not msg.is_fd
            continue
        m, data = MESSAGES[fid], bytes(msg.data)
        assert (msg.is_fd, msg.bitrate_switch, len(data)) == (True, True, 20)
        freshness[fid] = value = freshness.get(fid, 0) + 1  # one up per frame, from 1
        assert int.from_bytes(data[8:10], "little") == value & 0xFFFF and data[18:] == b"\0\0"
        mac = cmac.CMAC(algorithms.AES(TEST_KEYS[m.sender]))
        mac.update(m.secoc_data_id.to_bytes(2, "big") + data[:8] + value.to_bytes(4, "big"))
        assert data[10:18] == mac.finalize()[:8], (m.name, value)
        assert not any(data[m.dlc : 8])  # the classical bytes, zero padded
        checked += 1
    assert checked > 5 * 100 * 6 and set(freshness) == {f for f, m in MESSAGES.items() if m.secoc_data_id}


def _plant_frames(steps: int, keys, forge_from: int | None = None) -> list[list[can.Message]]:
    """Healthy driving's frames (demand 2000 Nm at 1000 rpm) from the plant's senders with `keys` (None: FD
    without SecOC); from step `forge_from` a forger's DRIVER_DEMAND follows each genuine one: full demand, a
    right E2E counter and CRC, no key."""
    plant, port = PlantFrames(), SecocPort(keys, PLANT_SENDERS)
    forger, counter = SecocPort(None, ()), 0
    out = []
    for k in range(steps):
        inp = copy.deepcopy(HEALTHY)
        inp.drv_torque, inp.inv_speed = 8000, [4000] * 4
        frames = []
        for msg in plant.step(k, inp):
            fid = msg.arbitration_id
            if fid in SECURED_IDS:
                msg = can.Message(arbitration_id=fid, data=port.protect(fid, bytes(msg.data)), is_fd=True,
                                  bitrate_switch=True, is_extended_id=False)  # fmt: skip
            frames.append(msg)
            if fid == DRIVER_DEMAND.frame_id and forge_from is not None and k >= forge_from:
                counter = bytes(msg.data)[1] & 0x0F if keys is None else counter
                forged = CODECS[fid].pack((counter + 1) % 15, 1, 1, 32000, 0)  # 8000 Nm demand
                frames.append(can.Message(arbitration_id=fid, data=forger.protect(fid, bytes(forged)), is_fd=True,
                                          bitrate_switch=True, is_extended_id=False))  # fmt: skip
        out.append(frames)
    return out


def _status(answer: list[can.Message]) -> list[int]:
    msg = next(m for m in answer if m.arbitration_id == VCU_STATUS.frame_id)
    return CODECS[VCU_STATUS.frame_id].unpack(bytes(msg.data)[: VCU_STATUS.dlc])


def _flags(status: list[int]) -> int:
    return sum(bit << b for b, bit in enumerate(status[5:21]))


def test_a_vcu_with_a_wrong_key_for_the_driver_refuses_its_demand_and_goes_safe(vcu_c):
    wrong = {**TEST_KEYS, "DRIVER": bytes(16)}
    steps = _plant_frames(60, TEST_KEYS)
    python = VcuLogic(Vcu(CALIBRATION, VDCLINK), FdBus(wrong))
    c = CVcu(vcu_c, VDCLINK).node_logic(FdBus(wrong))
    answers = lockstep_frames(python, steps)
    assert lockstep(c, steps) == [[(m.arbitration_id, bytes(m.data)) for m in a] for a in answers]
    last = _status(answers[-1])
    assert last[2] == SAFE and _flags(last) & FLT_DRIVER_STALE and _flags(last) & FLT_AUTH
    assert python.mailbox.receiver.rejected[Rejection.AUTHENTICATION] == 60  # every demand, nothing else
    assert list(c.counts.rejected) == python.mailbox.receiver.rejected


@pytest.mark.parametrize("secured", [False, True])
def test_a_forged_demand_commands_torque_without_secoc_and_is_refused_with_it(vcu_c, secured):
    keys = TEST_KEYS if secured else None
    steps = _plant_frames(80, keys, forge_from=40)
    for logic in (VcuLogic(Vcu(CALIBRATION, VDCLINK), FdBus(keys)), CVcu(vcu_c, VDCLINK).node_logic(FdBus(keys))):
        answers = lockstep_frames(logic, steps)
        assert _status(answers[39])[2] == NORMAL
        demand_raw = [CODECS[fid].unpack(bytes(m.data)[:4])[4] for m in answers[-1]
                      if (fid := m.arbitration_id) in SECURED_IDS and fid < 0x0A4]  # fmt: skip
        honest = [CODECS[fid].unpack(bytes(m.data)[:4])[4] for m in answers[39]
                  if (fid := m.arbitration_id) in SECURED_IDS and fid < 0x0A4]  # fmt: skip
        if secured:  # the forger's frames fail SecOC: the honest demand's torque, the authentication flag up
            assert demand_raw == honest and _flags(_status(answers[-1])) & FLT_AUTH
        else:  # the finding: the forged 8000 Nm demand is taken, the torque commanded rises past the honest one
            assert sum(demand_raw) > sum(honest) and not _flags(_status(answers[-1])) & FLT_AUTH




@settings(max_examples=150, deadline=None)
@given(
    frames=st.lists(
        st.one_of(
            st.tuples(st.just("random"), st.sampled_from(sorted(SECURED_IDS | {0x7FF, 0x123})),
                      st.sampled_from((*FD_LENGTHS, 19, 21, 65)), st.randoms(use_true_random=False)),
            st.tuples(st.just("flip"), st.integers(0, 159), st.integers(0, 39)),
        ),
        max_size=60,
    )
)  # fmt: skip
def test_no_random_fd_frame_or_flipped_authentic_one_is_accepted_by_the_ecu(vcu_c, frames):
    """Random frames on the secured IDs (any length, valid FD or not) and authentic frames with one bit flipped, at
    the C ECU and the Python firmware with SecOC: none accepted, the same counts, never an exception."""
    plant = _plant_frames(40, TEST_KEYS)
    authentic = [m for step in plant for m in step if m.arbitration_id in SECURED_IDS]
    c = CVcu(vcu_c, VDCLINK).node_logic(FdBus(TEST_KEYS))
    python = VcuLogic(Vcu(CALIBRATION, VDCLINK), FdBus(TEST_KEYS))
    for item in frames:
        if item[0] == "random":
            _, fid, length, rng = item
            msg = can.Message(arbitration_id=fid, data=rng.randbytes(length), is_fd=length > 8, is_extended_id=False)
        else:
            _, bit, pick = item
            base = authentic[pick % len(authentic)]
            data = bytearray(base.data)
            data[bit // 8] ^= 1 << (bit % 8)
            msg = can.Message(arbitration_id=base.arbitration_id, data=bytes(data), is_fd=True, bitrate_switch=True,
                              is_extended_id=False)  # fmt: skip
        for logic in (c, python):
            assert logic.receive(msg) == -1
    assert c.counts.accepted == python.mailbox.receiver.accepted == 0
    assert list(c.counts.rejected) == python.mailbox.receiver.rejected
    assert c.secoc_verdicts()[0] == python.fd.verdicts[0] == 0  # not one AUTHENTIC verdict


def test_a_log_of_the_secoc_bus_replays_bit_for_bit_with_its_keys_and_is_refused_without(segment, loss_map,
                                                                                        tmp_path):
    from hil.bench.secoc_keys import key_file_text
    from hil.cli.main import main

    log, keys = tmp_path / "fd.blf", tmp_path / "keys.toml"
    keys.write_text(key_file_text(TEST_KEYS))
    keys.chmod(0o600)
    run_in_process(segment.truncated(5.0), "vdclink", Vcu(CALIBRATION, VDCLINK), "fixed", DEFAULT, loss_map, bus=FD,
                   secoc_keys=TEST_KEYS, log_path=log)  # fmt: skip
    assert main(["replay", str(log), "--secoc", str(keys)]) == 0
    assert main(["replay", str(log)]) == 2  # its authenticators need the keys
    other = tmp_path / "other.toml"
    other.write_text(key_file_text({**TEST_KEYS, "VCU": bytes(16)}))
    other.chmod(0o600)
    assert main(["replay", str(log), "--secoc", str(other)]) == 4  # another VCU key: every frame differs
