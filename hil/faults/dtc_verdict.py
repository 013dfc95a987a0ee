"""The DTCs a fault scenario set, against the DTC each fault kind must set (its monitor's code, docs'
diagnostics page): the DTCs failed in the scenario's run (testFailedThisOperationCycle, the run being the
operation cycle) that the fault-free run did not fail."""

from __future__ import annotations

from typing import Any

from firmware_model import diag
from firmware_model.dtc import DtcMemory

# kind -> the DTC its fault must set (None: no detection is promised, `campaign.MATRIX`)
EXPECTED_DTC: dict[str, str | None] = {
    "loss": None,  # random losses: a timeout needs three in a row
    "loss_burst": "U1100-00",  # every node lost; the driver's controls first in the table
    "delay": "U0001-82",  # overtaken frames: their old counters
    "duplicate": "U0001-82",
    "bit_flip": "U0001-83",  # the CRC
    "stale": "U1100-00",  # the driver's demand frozen: repeated counters, then lost
    "wrong_dlc": "U0111-00",  # every BMS_STATUS refused: the BMS lost
    "babbling": "U0111-00",  # the flood outranks the BMS and the inverters (not the driver): each lost
    "bus_off": "U029C-00",  # the rear-left inverter gone: drive motor control module C
    "speed_drift": "P0500-64",
    "vdc_high": "P0A1F-64",
    # the attacks (`hil.faults.attacks`): without SecOC nothing is promised (the forgeries are taken, the E2E
    # counter sees at most the genuine sender's frames repeat); a flood loses every message on any bus
    "forged_demand": None,
    "forged_limit": None,
    "replay": None,
    "freshness_jump": None,
    "flood": "U1100-00",
    "wrong_key": None,
}
# on the CAN FD bus with SecOC, where it differs: a frame changed, repeated or late fails SecOC first
SECOC_DTC: dict[str, str | None] = {
    "delay": "U1101-00",  # an overtaken frame's freshness value is behind: a replay
    "duplicate": "U1101-00",
    "bit_flip": "U1101-00",
    "forged_demand": "U1101-00",
    "forged_limit": "U1101-00",
    "replay": "U1101-00",
    "freshness_jump": "U1101-00",
    "wrong_key": "U029A-00",  # the front-left inverter's frames all refused: drive motor control module A lost
}


def failed(image: bytes | None) -> set[str]:
    """The DTCs (J2012 names) failed in the operation cycle an image ends."""
    if image is None:
        return set()
    records = DtcMemory.parsed(image).records
    return {d.name for d, r in zip(diag.DTCS, records, strict=True) if r.status & diag.TFTOC}


def verdict(kind: str, image: bytes | None, baseline: bytes | None, secured: bool = False) -> dict[str, Any]:
    """dtcs: what the scenario set beyond the fault-free run; dtc_expected (on the SecOC bus when `secured`) and
    dtc_ok (None: nothing expected, or a VCU without a DTC memory readable by the bench)."""
    expected = SECOC_DTC.get(kind, EXPECTED_DTC[kind]) if secured else EXPECTED_DTC[kind]
    dtcs = sorted(failed(image) - failed(baseline))
    ok = None if expected is None or image is None else expected in dtcs
    return {"dtcs": dtcs, "dtc_expected": expected, "dtc_ok": ok}
