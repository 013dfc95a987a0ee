"""The ECU's diagnostics as data: its DTCs, its data identifiers and the UDS server's timing and security
constants. One source: the C server's tables (diag_tables.h/.c, `render_diag`), the DTC model (`dtc`), the
description file a tester loads (`hil.ecu.diag_description`) and the docs' tables are made from it.

DTCs (ISO 14229-1:2020 D.2, the 3-byte ISO 14229-1 DTC format): two bytes of an SAE J2012 code (P, C, B, U and
four hexadecimal digits) and a failure type byte (J2012 FTB). Each is one bit of the VCU's fault word
(`config.FLT_*`): the fault detector is the DTC's monitor, reporting every 10 ms step.
"""

from __future__ import annotations

from typing import NamedTuple

from firmware_model import config
from firmware_model.calib import Calibration

# -- DTC status (ISO 14229-1:2020 D.2.4, the DTCStatusMask bits) --------------------------------------------
TF = 0x01  # testFailed
TFTOC = 0x02  # testFailedThisOperationCycle
PDTC = 0x04  # pendingDTC
CDTC = 0x08  # confirmedDTC
TNCSLC = 0x10  # testNotCompletedSinceLastClear
TFSLC = 0x20  # testFailedSinceLastClear
TNCTOC = 0x40  # testNotCompletedThisOperationCycle
WIR = 0x80  # warningIndicatorRequested: no warning lamp here, so not supported
STATUS_AVAILABILITY_MASK = TF | TFTOC | PDTC | CDTC | TNCSLC | TFSLC | TNCTOC
STATUS_CLEARED = TNCSLC | TNCTOC  # after ClearDiagnosticInformation, and in a memory never written

# debounce (counter-based, AUTOSAR Dem style): the fault detection counter FDC in -128..127; a failed step
# adds `up` to max(FDC, 0) (jump up), a passed step takes `down` off min(FDC, 0) (jump down); failed at +127,
# passed at -128
FDC_FAILED, FDC_PASSED = 127, -128
AGING_CYCLES = 40  # operation cycles without a failure before a confirmed DTC ages out (its confirmedDTC bit)
# FTBs (SAE J2012-DA, failure type bytes)
FTB_NONE = 0x00  # no sub type information
FTB_PLAUSIBILITY = 0x64  # signal plausibility failure
FTB_COUNTER = 0x82  # alive / sequence counter incorrect / not updated
FTB_PROTECTION = 0x83  # value of signal protection calculation incorrect
FTB_INVALID = 0x86  # signal invalid
FTB_MISSING = 0x87  # missing message
_AREA = {"P": 0, "C": 1, "B": 2, "U": 3}


class Dtc(NamedTuple):
    code: str  # the J2012 code, "U0111"
    ftb: int
    flag: int  # its bit of the fault word (config.FLT_*)
    up: int  # debounce steps
    down: int
    text: str

    @property
    def number(self) -> int:
        """The 3-byte DTC: the J2012 code's two bytes (area in the top two bits), then the FTB."""
        high = (_AREA[self.code[0]] << 14) | int(self.code[1:], 16)
        return (high << 8) | self.ftb

    @property
    def name(self) -> str:
        return f"{self.code}-{self.ftb:02X}"


_IMMEDIATE = (127, 128)  # the fault word's own timeouts already debounce it: one step sets, one step heals
_EVENT = (32, 2)  # a rejected frame is an event of one step: four such steps in a row set it, 64 clean ones heal it
_RX = "a rejected frame in the step (any message)"
DTCS = (
    Dtc("U1100", FTB_NONE, config.FLT_DRIVER_STALE, *_IMMEDIATE,
        "Lost communication with the driver's controls (DRIVER_DEMAND); J2012 names no such node: "
        "a manufacturer-controlled code"),
    Dtc("U0111", FTB_NONE, config.FLT_BMS_STALE, *_IMMEDIATE,
        "Lost communication with battery energy control module A (BMS_STATUS)"),
    Dtc("U0111", FTB_MISSING, config.FLT_LIMITS_STALE, *_IMMEDIATE,
        "Battery energy control module A: missing message (BMS_LIMITS)"),
    *(Dtc(f"U029{'ABCD'[w]}", FTB_NONE, config.FLT_INV_STALE0 << w, *_IMMEDIATE,
          f"Lost communication with drive motor control module {'ABCD'[w]} (INV_{wheel}_STATUS)")
      for w, wheel in enumerate(("FL", "FR", "RL", "RR"))),
    Dtc("U0001", FTB_PROTECTION, config.FLT_CRC, *_EVENT,
        f"High speed CAN bus: value of signal protection calculation incorrect (E2E CRC; {_RX})"),
    Dtc("U0001", FTB_COUNTER, config.FLT_COUNTER, *_EVENT,
        f"High speed CAN bus: alive / sequence counter incorrect (E2E counter; {_RX})"),
    Dtc("U0001", FTB_INVALID, config.FLT_RANGE, *_EVENT,
        "High speed CAN bus: signal invalid (a signal outside its DBC range)"),
    Dtc("P0500", FTB_PLAUSIBILITY, config.FLT_SPEED_PLAUSIBILITY, *_IMMEDIATE,
        "Vehicle speed sensor A: signal plausibility failure (the wheel speeds disagree)"),
    Dtc("P0A1F", FTB_NONE, config.FLT_BATTERY, *_IMMEDIATE,
        "Battery energy control module: the pack reports a fault (BMS_STATUS)"),
    Dtc("P0A1B", FTB_NONE, config.FLT_INVERTER, *_IMMEDIATE,
        "Drive motor control module: an inverter reports FAULT"),
    Dtc("P2299", FTB_NONE, config.FLT_BRAKE_OVERRIDE, *_IMMEDIATE,
        "Brake pedal position / accelerator pedal position incompatible (brake override)"),
    Dtc("P0A1F", FTB_PLAUSIBILITY, config.FLT_VDC_PLAUSIBILITY, *_IMMEDIATE,
        "Battery energy control module: signal plausibility failure (pack voltage against its SOC and current)"),
    Dtc("U1101", FTB_NONE, config.FLT_AUTH, *_EVENT,
        f"Secured message failed authentication (SecOC: authenticator, freshness value or form; {_RX}); J2012 "
        "names no such failure: a manufacturer-controlled code"),
)  # fmt: skip

# -- Snapshot (freeze frame) and data identifiers ----------------------------------------------------------
SNAPSHOT_RECORD = 0x01  # the one snapshot record: the conditions at the first detection since the last clear
EXTENDED_OCCURRENCE, EXTENDED_AGING = 0x01, 0x02  # extended data records, one byte each


class Did(NamedTuple):
    number: int
    name: str
    kind: str  # "ascii", "i32" (big-endian words, `count` of them), "u8"
    count: int  # words of an i32 or u8 DID; characters of an ascii one (its fixed length)
    signal: str  # the DBC signal whose raw counts it carries (its scale and unit, the vehicle's wire's), or ""
    scale: tuple[int, int]  # else: physical = raw * scale[0] / scale[1], in `unit`
    unit: str
    snapshot: bool  # a member of the snapshot record, in this order
    writable: bool  # WriteDataByIdentifier (extended session, unlocked, at standstill)
    text: str

    @property
    def size(self) -> int:
        return self.count * (4 if self.kind == "i32" else 1)


ASCII_DID_LENGTH = 32  # identification strings: padded with spaces to this length
DIDS = (
    Did(0xF189, "software_version", "ascii", ASCII_DID_LENGTH, "", (1, 1), "", False, False,
        "ECU software version number (ISO 14229-1 C.1 F189)"),
    Did(0xF182, "calibration_id", "ascii", ASCII_DID_LENGTH, "", (1, 1), "", False, False,
        "application data identification (F182): the calibration's source hash, the XCP EPK"),
    Did(0xF197, "vehicle_name", "ascii", ASCII_DID_LENGTH, "", (1, 1), "", False, False,
        "system name (F197): the vehicle file the calibration comes from"),
    Did(0x0100, "cycle_time", "i32", 1, "", (1, 100), "s", True, False, "time since the operation cycle began"),
    Did(0x0101, "wheel_speeds", "i32", 4, "Inv_MotorSpeed", (1, 1), "", True, False,
        "Inv_MotorSpeed of FL, FR, RL, RR as last received"),
    Did(0x0102, "soc", "i32", 1, "Bms_Soc", (1, 1), "", True, False, "Bms_Soc as last received"),
    Did(0x0103, "vdc", "i32", 1, "Vcu_VdcUsed", (1, 1), "", True, False,
        "the DC-link voltage the step used (Vcu_VdcUsed)"),
    Did(0x0104, "driver_demand", "i32", 1, "Drv_TorqueDemand", (1, 1), "", True, False,
        "Drv_TorqueDemand as last received"),
    Did(0x0105, "vcu_mode", "u8", 1, "Vcu_Mode", (1, 1), "", True, False, "Vcu_Mode: 0 NORMAL, 1 DEGRADED, 2 SAFE"),
    Did(0x0106, "strategy", "u8", 1, "Vcu_Strategy", (1, 1), "", False, True,
        "the active split strategy: 0 uniform, 1 vnorm, 2 vdclink (written: from the next step)"),
)  # fmt: skip
SNAPSHOT_DIDS = tuple(d for d in DIDS if d.snapshot)

# -- The server (ISO 14229-1:2020, ISO 15765-2:2016) ---------------------------------------------------------
P2_SERVER_MS = 50  # DiagnosticSessionControl's response: P2server_max, 1 ms units
P2_STAR_SERVER_MS = 5000  # P2*server_max (10 ms units on the wire)
S3_SERVER_TICKS = 500  # 5 s without a request: a non-default session ends
SECURITY_SECRET = 0x5544_5331  # SecurityAccess level 1's secret ("UDS1"), the build's (seed_key.h's key function)
SECURITY_ATTEMPTS = 3  # wrong keys before the lockout
SECURITY_DELAY_TICKS = 1000  # the lockout's delay, 10 s
STANDSTILL_SPEED_RAW = 40  # 10 rpm: every wheel below it counts as standstill (ECUReset, strategy writes)
ISOTP_N_BS_TICKS = 100  # 1 s for the tester's flow control (N_Bs)
ISOTP_N_CR_TICKS = 100  # 1 s between consecutive frames received (N_Cr)
ISOTP_RX_BYTES = 64  # the longest request (a first frame announcing more gets FC overflow)
ISOTP_TX_BYTES = 256  # the longest response
ISOTP_PADDING = 0xCC
ISOTP_MAX_WAIT = 8  # flow-control WAIT frames in a row before the transmission is abandoned (N_WFTmax)
ISOTP_BURST = 8  # frames the ECU sends in a row (on a frame received, or in a step); the rest at the next step


def dtc_nv_magic() -> int:
    """The DTC memory's layout mark in its non-volatile image: version 1 and the number of DTCs."""
    return 0x44540100 | len(DTCS)


def vehicle_name(cal: Calibration) -> str:
    """The vehicle the calibration was made for, from its first source line ("vehicle file: NAME, sha ...")."""
    first = cal.source[0] if cal.source else ""
    return first.removeprefix("vehicle file: ").split(",")[0] if first.startswith("vehicle file: ") else "unknown"


def software_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return f"shuttle-hil {version('shuttle-hil')}"
    except PackageNotFoundError:
        return "shuttle-hil (source)"


def identification(cal: Calibration) -> dict[int, str]:
    """The ASCII DIDs' values, padded to ASCII_DID_LENGTH."""
    values = {0xF189: software_version(), 0xF182: cal.source_hash, 0xF197: vehicle_name(cal)}
    return {k: v[:ASCII_DID_LENGTH].ljust(ASCII_DID_LENGTH) for k, v in values.items()}
