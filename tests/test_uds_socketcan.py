"""A workshop tester on vcan0 in the guest, over the kernel's ISO-TP sockets: `shuttle-hil diag --kernel-isotp`
against `shuttle-hil ecu --controller pil` (the Cortex-M4 firmware in QEMU, its DTC memory in an emulated flash
file). A fault campaign scenario's fault (the rear-left inverter in bus off, through the `shuttle-faulty`
interface under `shuttle-hil plant`) sets its DTC; a later power cycle of the ECU (a new QEMU) reads it back
with its status and freeze frame; the tester clears it; a second faulty run sets it again. Runs in the guest
(`shuttle-hil vcan-guest -- python -m pytest -m socketcan ...`)."""

from __future__ import annotations

import json
import subprocess
import time

import can
import pytest

from tests.test_socketcan import BUS, CHANNEL, PROCESS_TIMEOUT_S, _script

pytestmark = pytest.mark.socketcan

FAULTY = ["--interface", "shuttle-faulty", "--channel", "vcan0", "--bus-kwargs", "wrapped_interface=socketcan",
          "fault=bus_off", "target=INV_RL", "start_s=3.0", "duration_s=2.0"]  # fmt: skip
FAILED_BITS = "0x2D"  # testFailed, pendingDTC, confirmedDTC, testFailedSinceLastClear


def _ecu(nv) -> subprocess.Popen:
    """`shuttle-hil ecu --controller pil` started, and answering TesterPresent (QEMU up, its port open)."""
    ecu = subprocess.Popen([_script(), "ecu", *BUS, "--controller", "pil", "--nv", str(nv), "--peer-timeout", "600",
                            "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    bus = can.Bus(interface="socketcan", channel=CHANNEL)
    bus.set_filters([{"can_id": 0x7E8, "can_mask": 0x7FF}])
    give_up = time.monotonic() + PROCESS_TIMEOUT_S
    try:
        while True:
            assert ecu.poll() is None, ecu.communicate()[1]
            bus.send(can.Message(arbitration_id=0x7E0, data=b"\x02\x3e\x00", is_extended_id=False))
            if bus.recv(1.0) is not None:
                return ecu
            assert time.monotonic() < give_up, "the ECU never answered TesterPresent"
    finally:
        bus.shutdown()


def _diag(*argv: str):
    proc = subprocess.run([_script(), "diag", *BUS, "--kernel-isotp", *argv, "--json"], capture_output=True,
                          text=True, timeout=PROCESS_TIMEOUT_S)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def _faulty_run(ecu: subprocess.Popen) -> None:
    plant = subprocess.run([_script(), "plant", *FAULTY, "--duration", "12", "--quiet", "--peer-timeout", "600"],
                           capture_output=True, text=True, timeout=PROCESS_TIMEOUT_S)  # fmt: skip
    assert plant.returncode == 0, plant.stderr
    ecu.communicate(timeout=PROCESS_TIMEOUT_S)  # the run's END ends the ECU too
    assert ecu.returncode == 0


def test_diag_reads_a_scenarios_dtc_from_the_pil_ecu_after_a_power_cycle_clears_it_and_sees_it_return(vcan0,
                                                                                                       tmp_path):
    subprocess.run(["modprobe", "can-isotp"], check=True)
    nv = tmp_path / "dtc.nv"
    ecu = _ecu(nv)
    try:
        assert _diag("--read-dtc", "--mask", FAILED_BITS) == []  # a new ECU: an empty memory
        _faulty_run(ecu)
        ecu = _ecu(nv)  # power on again (a new QEMU): the memory from the emulated flash
        rows = _diag("--read-dtc", "--mask", FAILED_BITS)
        assert [r["dtc"] for r in rows] == ["U029C-00"]  # drive motor control module C: the rear-left inverter
        row = rows[0]
        assert row["status"] == 0x6C  # pending, confirmed, failed since the clear; a new cycle, not yet tested
        # the step that saw it left NORMAL: DEGRADED, or SAFE when the fault's wall-clock start fell in the run's
        # first 20 steps (the VCU starts in SAFE; the guest's lockstep pace decides)
        assert row["snapshot"]["vcu_mode"] in (1, 2) and row["snapshot"]["cycle_time"] > 0
        assert row["extended"] == {"occurrence_counter": 1, "aging_counter": 0}
        assert _diag("--clear-dtc") == {"cleared": "all"}
        assert _diag("--read-dtc", "--mask", FAILED_BITS) == []
        _faulty_run(ecu)
        ecu = _ecu(nv)
        assert [r["dtc"] for r in _diag("--read-dtc", "--mask", FAILED_BITS)] == ["U029C-00"]  # back
        assert _diag("--read-did", "vehicle_name") == {"vehicle_name": "shuttle"}
    finally:
        ecu.kill()
        ecu.communicate()
