"""The ECU's DTC memory: the C twin is firmware_model/c/uds/dtc.c (held bit-exact, non-volatile image and all).

Each DTC's monitor is one bit of the VCU's fault word, judged every 10 ms step through a counter debounce
(`diag`); the status bits follow ISO 14229-1:2020 Annex D:
- failed (FDC reaches +127): testFailed, testFailedThisOperationCycle, pendingDTC, confirmedDTC (confirmed at
  the first failed operation cycle) and testFailedSinceLastClear set; both testNotCompleted bits cleared; the
  aging counter back to 0; on a not-failed -> failed change the occurrence counter counts (saturating at 255) and,
  the first time since the last clear, the snapshot records the conditions;
- passed (FDC reaches -128): testFailed and both testNotCompleted bits cleared;
- an operation cycle begins (power on, ECUReset, a restored memory): a DTC whose test completed in the cycle that
  ended without failing loses pendingDTC and, if confirmed, ages by one cycle (confirmedDTC cleared after
  `diag.AGING_CYCLES`); then testFailedThisOperationCycle cleared and testNotCompletedThisOperationCycle set;
  testFailed is kept (the last result), the FDC restarts at 0;
- cleared (ClearDiagnosticInformation): status `diag.STATUS_CLEARED`, counters 0, no snapshot.

The non-volatile image (`nv_bytes`): a magic word, per DTC its snapshot (nine int32: cycle time, four wheel
speeds, SOC, V_dc, demand, mode), status, occurrence, aging, snapshot-stored bytes, then the CRC-32 (IEEE 802.3,
zlib's) of the bytes before it; little-endian, as the Cortex-M4 stores it.
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field

from firmware_model import diag

SNAPSHOT_WORDS = 9
_RECORD = struct.Struct("<9i4B")
RECORD_BYTES = _RECORD.size
NV_BYTES = 4 + len(diag.DTCS) * RECORD_BYTES + 4


class NvError(ValueError):
    """A non-volatile image that is not this build's DTC memory (size, magic or CRC)."""


@dataclass
class Record:
    status: int = diag.STATUS_CLEARED
    occurrence: int = 0
    aging: int = 0
    stored: int = 0
    snapshot: tuple[int, ...] = (0,) * SNAPSHOT_WORDS


@dataclass
class DtcMemory:
    records: list[Record] = field(default_factory=lambda: [Record() for _ in diag.DTCS])
    fdc: list[int] = field(default_factory=lambda: [0] * len(diag.DTCS))
    cycle_steps: int = 0
    dirty: bool = False  # the image changed since the platform last stored it

    def __post_init__(self) -> None:
        self.start_cycle()  # power on: as dtc_init

    def step(self, fault_flags: int, conditions: tuple[int, ...], setting_on: bool = True) -> None:
        """One 10 ms step's monitor results; `conditions` the snapshot's words but the first (the cycle time).
        With DTC setting off (ControlDTCSetting) the results are ignored: the cycle's time goes on."""
        for i, d in enumerate(diag.DTCS if setting_on else ()):
            failing = (fault_flags & d.flag) != 0
            f = self.fdc[i]
            f = min(diag.FDC_FAILED, max(f, 0) + d.up) if failing else max(diag.FDC_PASSED, min(f, 0) - d.down)
            self.fdc[i] = f
            r = self.records[i]
            before = (r.status, r.occurrence, r.aging, r.stored)
            if f == diag.FDC_FAILED:
                if not r.status & diag.TF:
                    r.occurrence = min(r.occurrence + 1, 255)
                    if not r.stored:
                        r.snapshot = (self.cycle_steps, *conditions)
                        r.stored = 1
                r.status |= diag.TF | diag.TFTOC | diag.PDTC | diag.CDTC | diag.TFSLC
                r.status &= ~(diag.TNCSLC | diag.TNCTOC)
                r.aging = 0
            elif f == diag.FDC_PASSED:
                r.status &= ~(diag.TF | diag.TNCSLC | diag.TNCTOC)
            self.dirty |= before != (r.status, r.occurrence, r.aging, r.stored)
        self.cycle_steps += 1

    def start_cycle(self) -> None:
        """An operation cycle begins (see the module's docstring)."""
        for r in self.records:
            if not r.status & (diag.TNCTOC | diag.TFTOC):
                r.status &= ~diag.PDTC
                if r.status & diag.CDTC:
                    r.aging += 1
                    if r.aging >= diag.AGING_CYCLES:
                        r.status &= ~diag.CDTC
                        r.aging = 0
            r.status = (r.status & ~diag.TFTOC) | diag.TNCTOC
        self.fdc = [0] * len(diag.DTCS)
        self.cycle_steps = 0
        self.dirty = True

    def clear(self, group: int) -> bool:
        """ClearDiagnosticInformation of one DTC (its 3-byte number) or of all (0xFFFFFF); False: no such group."""
        chosen = [i for i, d in enumerate(diag.DTCS) if group in (0xFFFFFF, d.number)]
        for i in chosen:
            self.records[i] = Record()
            self.fdc[i] = 0
        self.dirty |= bool(chosen)
        return bool(chosen)

    def nv_bytes(self) -> bytes:
        body = struct.pack("<I", diag.dtc_nv_magic()) + b"".join(
            _RECORD.pack(*r.snapshot, r.status, r.occurrence, r.aging, r.stored) for r in self.records
        )
        return body + struct.pack("<I", zlib.crc32(body))

    def conditions(self, inp, out) -> tuple[int, ...]:
        """The snapshot's words after the cycle time, from the step's inputs (the values last received) and
        outputs: the wheel speeds, SOC, V_dc used, driver demand, mode (the snapshot DIDs, `diag.SNAPSHOT_DIDS`)."""
        return (*inp.inv_speed, inp.bms_soc, out.vdc_used, inp.drv_torque, out.vcu_mode)

    @classmethod
    def parsed(cls, image: bytes) -> DtcMemory:
        """The memory an NV image holds, as it stands (NvError if it is not a valid image)."""
        if len(image) != NV_BYTES:
            raise NvError(f"DTC memory image of {len(image)} bytes, not {NV_BYTES}")
        if struct.unpack_from("<I", image)[0] != diag.dtc_nv_magic():
            raise NvError("DTC memory image of another layout (magic word)")
        if struct.unpack_from("<I", image, NV_BYTES - 4)[0] != zlib.crc32(image[:-4]):
            raise NvError("DTC memory image with a wrong CRC")
        memory = cls()
        for i in range(len(diag.DTCS)):
            *snapshot, status, occurrence, aging, stored = _RECORD.unpack_from(image, 4 + i * RECORD_BYTES)
            memory.records[i] = Record(status, occurrence, aging, stored, tuple(snapshot))
        return memory

    @classmethod
    def restored(cls, image: bytes) -> DtcMemory:
        """The memory an NV image holds, a new operation cycle begun (power on)."""
        memory = cls.parsed(image)
        memory.start_cycle()
        return memory
