"""atheris harness: the plant's side of the wire (`hil.bench.plant_port.PlantPort.received`, its receive path
`firmware_model.wire_rx` with E2E, and the inverters applying what it passes) over a sequence of frames from a
hostile VCU.

Input: one configuration byte (bit 0: the CAN FD bus, without keys; bit 1: sealed), then the ecu harness's records
([id low, id high (11 bits), length | 0x80 for a CAN FD frame, payload]: `bench.fuzz_records.ecu_input`). After
each HIL_TICK_ACK frame the inverters step once. Sealed, every frame of a message with an E2E data ID gets the CRC
its bytes call for (autosar-e2e's Profile 1 protect, its counter as the input has it): the fuzzer's changes to a
command's signals then reach the inverters, which a CRC it cannot forge kept them from.

Invariants (an AssertionError "invariant broken: ..." is a finding; any other exception too): `received` raises
nothing; each torque the inverters apply is within the DBC's TrqCmd_Setpoint range and is what the DBC
(cantools) decodes of the wheel's last command the receive path took: its setpoint, 0 when TrqCmd_Enable is not
1 or TrqCmd_Mode is OFF, and 0 once the command is more than COMMAND_TIMEOUT_STEPS steps old; the gamma the plant
takes from VCU_STATUS within the DBC's Vcu_Gamma range; every frame taken passes autosar-e2e's Profile 1 check
(its CRC over the DBC's E2EDataID of the message); each frame counted once (received or foreign)."""

from __future__ import annotations

import logging
import os
import sys
from pathlib import Path

import atheris

sys.path.append(str(Path(__file__).resolve().parents[2]))  # the bench package, after the installed ones
# imported before the block, so not instrumented: the plant's numba kernels, instrumented, would be compiled anew
# (for minutes) on every start
import can
import e2e as autosar_e2e

import plant.simulate  # noqa: F401
from bench.fuzz_records import ecu_input

with atheris.instrument_imports():
    from dbc import database
    from firmware_model.secoc_port import FdBus
    from firmware_model.tx_map import COMMAND_IDS, STATUS_ID
    from hil.bench.plant_port import TICK_ID, PlantPort
    from plant.params import DEFAULT

COMMAND_TIMEOUT_STEPS = 3  # an inverter without a valid command for more than 3 steps (30 ms) applies 0 Nm: the
# design's figure (docs/design/hil.md), stated here, not taken from the code under test
DB = database()
COMMAND = DB.get_message_by_frame_id(COMMAND_IDS[0])  # FL's; FR, RL and RR have its layout
MODES = COMMAND.get_signal_by_name("TrqCmd_Mode").choices
SETPOINT = COMMAND.get_signal_by_name("TrqCmd_Setpoint")
GAMMA = DB.get_message_by_frame_id(STATUS_ID).get_signal_by_name("Vcu_Gamma")
MESSAGES = {m.frame_id: m for m in DB.messages}
BUS = can.Bus(interface="virtual", channel="fuzz-plant-rx", receive_own_messages=False)


def broken(what: str) -> None:
    raise AssertionError(f"invariant broken: {what}")


def expected_nm(command: bytes | None, steps_old: int) -> float:
    """What an inverter applies, from the DBC alone (cantools' decoding of the last command taken)."""
    if command is None or steps_old > COMMAND_TIMEOUT_STEPS:
        return 0.0
    signals = COMMAND.decode(command, decode_choices=False)
    on = signals["TrqCmd_Enable"] == 1 and MODES[signals["TrqCmd_Mode"]] != "OFF"
    return float(signals["TrqCmd_Setpoint"]) if on else 0.0


def sealed(msg: can.Message) -> can.Message:
    """`msg` with the E2E CRC its bytes call for (if its message has a data ID and the frame its length)."""
    message = MESSAGES.get(msg.arbitration_id)
    if message is None or "E2EDataID" not in message.dbc.attributes or len(msg.data) < message.length:
        return msg
    data = bytearray(msg.data)
    autosar_e2e.p01.e2e_p01_protect(data, message.dbc.attributes["E2EDataID"].value, length=message.length,
                                    increment_counter=False)  # fmt: skip
    msg.data = data
    return msg


def test_one_input(data: bytes) -> None:
    config, frames = ecu_input(data)
    if config & 2:
        frames = [sealed(m) for m in frames]
    port = PlantPort(BUS, DEFAULT, fd=FdBus(None) if config & 1 else None)
    taken: list[bytes | None] = [None] * 4  # each wheel's last command the receive path took
    steps_old = [0] * 4
    for msg in frames:
        before, accepted = port.timing.received + port.timing.foreign, port.rx.accepted
        port.received(msg)
        fid = msg.arbitration_id
        if port.rx.accepted > accepted:  # the data ID and length from the DBC, not from the wire's own tables
            message = MESSAGES[fid]
            data_id = message.dbc.attributes["E2EDataID"].value
            if not autosar_e2e.p01.e2e_p01_check(bytearray(msg.data[: message.length]), data_id):
                broken(f"frame {fid:#x} {bytes(msg.data).hex()} taken, its E2E check fails (autosar-e2e)")
        if fid in COMMAND_IDS and port.rx.accepted > accepted and not msg.is_extended_id:
            taken[fid - COMMAND_IDS[0]], steps_old[fid - COMMAND_IDS[0]] = bytes(msg.data[: COMMAND.length]), 0
        if port.timing.received + port.timing.foreign not in (before, before + 1):  # START is not counted
            broken(f"frame {fid:#x} counted {port.timing.received + port.timing.foreign - before} times")
        if not GAMMA.minimum <= port.gamma <= GAMMA.maximum:
            broken(f"gamma {port.gamma} outside {GAMMA.minimum}..{GAMMA.maximum}")
        if fid == TICK_ID:
            for w, torque in enumerate(port.inverters.torques_nm()):
                if not SETPOINT.minimum <= torque <= SETPOINT.maximum:
                    broken(f"wheel {w} torque {torque} Nm outside {SETPOINT.minimum}..{SETPOINT.maximum}")
                want = expected_nm(taken[w], steps_old[w])
                if abs(torque - want) > 1e-9:
                    broken(f"wheel {w} applies {torque} Nm, its last command taken says {want} Nm")
                steps_old[w] += 1


if __name__ == "__main__":
    logging.disable(logging.CRITICAL)  # python-can's readers warn on every line they skip
    launcher = os.environ.get("SHUTTLE_HIL_FUZZ_LAUNCHER", sys.argv[0])  # what libFuzzer's -merge=1 runs again
    atheris.Setup([launcher, *sys.argv[1:]], test_one_input)
    atheris.Fuzz()
