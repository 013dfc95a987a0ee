"""The ECU application in C (ecu.c: receive path, mailbox, step, transmit) against the Python model of the node
(`firmware_model.wire_rx`, `rx_map`, `tx_map` and `hil.bench.vcu_node.VcuLogic`), frame for frame."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest

from bench.fuzz_corpus import harness_keys
from bench.fuzz_records import ecu_input
from dbc import transport_ids
from firmware_model.calibration import CALIBRATION
from firmware_model.io import Inputs
from firmware_model.secoc import Verdict
from firmware_model.secoc_port import FdBus
from firmware_model.vcu import Vcu
from firmware_model.wire_layout import SECOC_SENDERS
from firmware_model.wire_rx import Rejection
from hil.bench.frames import FRAME_BRS, FRAME_FDF, frame_flags
from hil.bench.vcu_node import VcuLogic
from hil.ecu.host_c import CVcu
from tests.vcu_inputs import TEST_KEYS, frame_steps, secured_steps


def drive(logic, steps) -> list[list[tuple[int, bytes]]]:
    """Each step's frames into the logic, answering every accepted tick as the lockstep node does; every 7th
    step also takes a real-time step (`step()`) before its tick."""
    answers = []
    for k, frames in enumerate(steps):
        out = []
        for msg in frames:
            tick = logic.receive(msg)
            if tick >= 0:
                out += logic.on_tick(tick)
        if k % 7 == 3:
            out += logic.step()
        answers.append([(f.arbitration_id, bytes(f.data)) for f in out])
    return answers


@pytest.mark.parametrize(
    ("strategy", "bus"), [(0, "classical"), (1, "classical"), (2, "classical"), (2, "fd"), (0, "secoc"), (2, "secoc")]
)
def test_the_c_application_answers_seeded_bus_traffic_frame_for_frame_as_the_python_node(vcu_c, strategy, bus):
    fd = {"classical": None, "fd": FdBus(), "secoc": FdBus(TEST_KEYS)}[bus]
    steps = frame_steps(strategy + 100, 3000)
    if fd is not None:
        steps = secured_steps(steps, fd.keys, strategy)
    python = VcuLogic(Vcu(CALIBRATION, strategy), fd)
    c = CVcu(vcu_c, strategy).node_logic(fd)
    assert drive(c, steps) == drive(python, steps)
    rejected = python.mailbox.receiver.rejected
    assert list(c.counts.rejected) == rejected
    assert c.counts.accepted == python.mailbox.receiver.accepted
    assert c.steps == python.steps
    # the traffic reaches every rejection (SecOC's on its bus) and the accepted path, and the ticks are answered
    assert all(rejected[why] > 0 for why in Rejection if why != Rejection.AUTHENTICATION or bus == "secoc")
    assert python.steps > 2000
    if fd is not None:
        assert c.secoc_verdicts() == python.fd.verdicts
        reached = {Verdict(v) for v, n in enumerate(python.fd.verdicts) if n}
        assert reached == ({Verdict.AUTHENTIC} if bus == "fd" else set(Verdict))


def test_the_c_application_answers_hil_tick_end_with_nothing_and_start_with_its_ack_alone(vcu_c):
    from hil.bench.clock import END, START

    c, python = CVcu(vcu_c, 2).node_logic(), VcuLogic(Vcu(CALIBRATION, 2))
    for logic in (c, python):
        assert logic.on_tick(END) == []
        assert len(logic.on_tick(START)) == 1 and logic.steps == 0  # the acknowledgement, no step
    assert [bytes(f.data) for f in c.on_tick(START)] == [bytes(f.data) for f in python.on_tick(START)]


def test_the_c_application_brakes_within_the_bms_charge_power_limit_as_the_python_node(vcu_c):
    """Through frames: into NORMAL, driving, then braking at 2000 rpm with a 3 kW charge limit (every BMS_LIMITS
    field distinct, so that a C that files one field for another answers differently)."""
    from tests.vcu_inputs import HEALTHY, PlantFrames, lockstep

    def inputs(demand: int) -> Inputs:
        inp = copy.deepcopy(HEALTHY)
        inp.drv_torque, inp.inv_speed = demand, [8000] * 4
        inp.lim_discharge_power, inp.lim_charge_power, inp.lim_discharge_current, inp.lim_charge_current = (
            5900, 300, 200, 250,
        )  # fmt: skip
        return inp

    plant = PlantFrames()
    steps = [plant.step(k, inputs(8000 if k < 40 else -20000)) for k in range(80)]
    c, python = CVcu(vcu_c, 2).node_logic(), VcuLogic(Vcu(CALIBRATION, 2))
    assert lockstep(c, steps) == lockstep(python, steps)
    assert python.mailbox.receiver.accepted == 80 * 8  # seven inputs and HIL_TICK a step, every one accepted


def test_a_valid_frame_of_every_dbc_message_is_accepted_by_the_c_and_the_python_node(vcu_c):
    """Every message the DBC defines, the VCU's own and the bench's tick included (a node may hear any of them):
    in range, with its Profile 1 CRC and a first counter, it is accepted, none rejected."""
    from firmware_model.wire_codec import CODECS
    from firmware_model.wire_layout import MESSAGES
    from hil.bench.frames import frame

    c, python = CVcu(vcu_c, 2).node_logic(), VcuLogic(Vcu(CALIBRATION, 2))
    for logic in (c, python):
        for layout in MESSAGES.values():
            logic.receive(
                frame(layout.frame_id, CODECS[layout.frame_id].pack(0, *(s.raw_min for s in layout.signals[2:])))
            )
    assert c.counts.accepted == python.mailbox.receiver.accepted == len(MESSAGES)
    assert sum(c.counts.rejected) == sum(python.mailbox.receiver.rejected) == 0


def test_the_c_application_has_no_memory_error_or_undefined_behaviour_under_asan_and_ubsan(tmp_path):
    """ASan + UBSan on the whole ECU (receive path, mailbox, step, transmit, tick) over seeded bus traffic:
    damaged, repeated, foreign and CAN FD frames among the plant's, on the classical bus and on the FD bus with
    SecOC (forged, replayed, flipped); each answer equals the Python node's, and its frames are 11-bit ones,
    classical or FD with the bit-rate switch, with nothing set past their length."""
    import struct
    import subprocess

    from hil.ecu.host_c import write_ecu_sources
    from tests.sanitize import build_sanitized

    exe = build_sanitized("ecu_driver", tmp_path, write_ecu_sources(tmp_path, CALIBRATION))
    for strategy, fd in ((0, None), (2, None), (2, FdBus(TEST_KEYS))):
        frames = [msg for step in frame_steps(strategy + 200, 1500) for msg in step]
        if fd is not None:
            frames = [msg for step in secured_steps([frames], fd.keys, 7) for msg in step]
        python, expected, records = VcuLogic(Vcu(CALIBRATION, strategy), fd), [], []
        for msg in frames:
            tick = python.receive(msg)
            answer = python.on_tick(tick) if tick >= 0 else []
            expected.append([(f.arbitration_id, bytes(f.data), f.is_fd) for f in answer])
            data = bytes(msg.data)[:64]
            records.append(struct.pack("<IBBxx64s", msg.arbitration_id, len(msg.data), frame_flags(msg), data))
        args, keys = ([], b"") if fd is None else (["2"], fd.key_bytes(SECOC_SENDERS))
        proc = subprocess.run([str(exe), str(strategy), *args], input=keys + b"".join(records), capture_output=True,
                              check=False)  # fmt: skip
        assert proc.returncode == 0, proc.stderr.decode()[-2000:]
        got, at = [], 0
        for _ in frames:
            (n,) = struct.unpack_from("<I", proc.stdout, at)
            at += 4
            answer = []
            for _ in range(n):
                fid, dlc, flags, reserved, data = struct.unpack_from("<IBBH64s", proc.stdout, at)
                fd_frame = flags == FRAME_FDF | FRAME_BRS  # 11-bit; FD with the bit-rate switch, or classical
                assert (flags in (0, FRAME_FDF | FRAME_BRS), reserved) == (True, 0) and not any(data[dlc:])
                answer.append((fid, data[:dlc], fd_frame))
                at += 72
            got.append(answer)
        assert at == len(proc.stdout) and got == expected


def test_the_ecu_refuses_a_bus_it_does_not_know_or_keys_of_the_wrong_length(vcu_c):
    import ctypes

    from hil.ecu.host_c import CEcuLogic

    logic = CEcuLogic(CVcu(vcu_c, 2).lib, 2)
    keys = b"".join(TEST_KEYS[s] for s in SECOC_SENDERS)
    set_bus = logic.lib.ecu_set_bus
    for bus, blob in ((0, b""), (3, keys), (2, keys[:-1]), (2, keys + b"\0")):
        assert not set_bus(logic._state, ctypes.c_uint32(bus), blob, ctypes.c_uint32(len(blob)))
    assert not set_bus(logic._state, ctypes.c_uint32(2), None, ctypes.c_uint32(len(keys)))
    with pytest.raises(ValueError, match="refused"):
        from hil.ecu.host_c import set_bus as configure

        configure(logic.lib, logic._state, FdBus({**TEST_KEYS, "VCU": b"short"}))


def test_a_frame_of_the_vcus_own_secured_message_is_refused_on_the_secoc_bus(vcu_c):
    """The ECU checks no message it sends itself: a 20-byte frame of one (a forger using its ID) fails SecOC."""
    import can

    from firmware_model.wire_layout import VCU_STATUS

    fd = FdBus(TEST_KEYS)
    c, python = CVcu(vcu_c, 2).node_logic(fd), VcuLogic(Vcu(CALIBRATION, 2), fd)
    forged = can.Message(arbitration_id=VCU_STATUS.frame_id, data=bytes(20), is_fd=True, is_extended_id=False)
    for logic in (c, python):
        assert logic.receive(forged) == -1
    why = Rejection.AUTHENTICATION
    assert c.counts.rejected[why] == python.mailbox.receiver.rejected[why] == 1
    assert c.secoc_verdicts() == python.fd.verdicts == [0, 1, 0, 0, 0]  # MAC_FAILED


def test_the_c_application_answers_the_fuzzers_corpus_frame_for_frame_as_the_python_node(vcu_c):
    """Differential fuzzing, offline: every input of the ecu harness's corpus (tests/fuzz/corpus/ecu: the bench's
    traffic and what fuzzing added) into the C and the Python node, without the tools' frames (XCP, UDS: the
    Python node has neither)."""
    tools = {*transport_ids("XCP"), *transport_ids("ISOTP")}
    compared = 0
    for path in sorted((Path(__file__).parent / "fuzz" / "corpus" / "ecu").iterdir()):
        config, frames = ecu_input(path.read_bytes())
        strategy, bus = (config >> 2) & 3, config & 3
        if strategy == 3 or config & 0x30:  # an unknown strategy; a tool logged in first
            continue
        fd = {1: FdBus(), 2: FdBus(harness_keys())}.get(bus)
        steps = [[m for m in frames if m.arbitration_id not in tools]]
        python = VcuLogic(Vcu(CALIBRATION, strategy), fd)
        c = CVcu(vcu_c, strategy).node_logic(fd)
        assert drive(c, steps) == drive(python, steps), path.name
        assert list(c.counts.rejected) == python.mailbox.receiver.rejected, path.name
        compared += 1
    assert compared >= 10
