"""The DTC memory: its status bits against ISO 14229-1:2020 Annex D's rules worked through by hand, its 3-byte
codes against udsoncan's reading of them, and the C (dtc.c) against the Python model on random fault words,
operation cycles and clears, non-volatile image and all."""

from __future__ import annotations

import ctypes
import struct
import zlib

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from udsoncan import Dtc as UdsDtc

from firmware_model import config, diag
from firmware_model.dtc import NV_BYTES, DtcMemory, NvError

BMS = next(i for i, d in enumerate(diag.DTCS) if d.flag == config.FLT_BMS_STALE)
CRC = next(i for i, d in enumerate(diag.DTCS) if d.flag == config.FLT_CRC)
NOW = (1, 2, 3, 4, 5000, 40000, 2500, 1)  # four wheel speeds, SOC, V_dc, demand, mode


def test_every_fault_flag_has_one_dtc_and_every_dtc_its_own_code():
    flags = [d.flag for d in diag.DTCS]
    assert sorted(flags) == [1 << b for b in range(config.N_FAULT_FLAGS)]
    assert len({d.number for d in diag.DTCS}) == len(diag.DTCS)


@pytest.mark.parametrize("dtc", diag.DTCS, ids=lambda d: d.name)
def test_a_dtcs_three_bytes_read_back_by_udsoncan_as_its_j2012_code(dtc):
    assert UdsDtc(dtc.number).id_iso() == dtc.name


class CDtc:
    """dtc.c through ctypes (the ECU library exports it)."""

    def __init__(self, lib: ctypes.CDLL) -> None:
        self.lib = lib
        lib.dtc_clear.restype = ctypes.c_bool
        lib.dtc_restore.restype = ctypes.c_bool
        lib.dtc_image.restype = ctypes.POINTER(ctypes.c_uint8)
        self.state = ctypes.create_string_buffer(4096)
        lib.dtc_init(self.state)

    def step(self, flags: int, conditions: tuple[int, ...], on: bool) -> None:
        words = (ctypes.c_int32 * 8)(*conditions)
        self.lib.dtc_step(self.state, ctypes.c_int32(flags), words, ctypes.c_bool(on))

    def image(self) -> bytes:
        size = ctypes.c_uint32()
        p = self.lib.dtc_image(self.state, ctypes.byref(size))
        return bytes(p[: size.value])


class CModel(CDtc):
    """dtc.c behind DtcMemory's interface (records parsed from its image; the FDCs and time from its state,
    after the image: dtc_memory_t's layout)."""

    def step(self, flags: int, conditions: tuple[int, ...], setting_on: bool = True) -> None:
        super().step(flags, conditions, setting_on)

    def start_cycle(self) -> None:
        self.lib.dtc_start_cycle(self.state)

    def clear(self, group: int) -> bool:
        return self.lib.dtc_clear(self.state, ctypes.c_uint32(group))

    @property
    def records(self):
        return DtcMemory.parsed(self.image()).records

    @property
    def fdc(self) -> list[int]:
        return list(struct.unpack_from(f"<{len(diag.DTCS)}i", self.state.raw, NV_BYTES))

    @property
    def cycle_steps(self) -> int:
        return struct.unpack_from("<I", self.state.raw, NV_BYTES + 4 * len(diag.DTCS))[0]


@pytest.fixture(params=["python", "c"])
def memory(request):
    """The model, or dtc.c: the scenarios below are the standard's, not either's."""
    return DtcMemory() if request.param == "python" else CModel(ctypes.CDLL(str(request.getfixturevalue("vcu_c"))))


ALL_FLAGS = (1 << config.N_FAULT_FLAGS) - 1

def _status(m: DtcMemory, i: int = BMS) -> int:
    return m.records[i].status


def test_status_bits_through_fail_heal_and_operation_cycles_as_annex_d_has_them(memory):
    m = memory
    assert _status(m) == 0x50  # testNotCompletedSinceLastClear, ...ThisOperationCycle: never tested
    m.step(config.FLT_BMS_STALE, NOW)
    assert _status(m) == 0x2F  # TF, TFTOC, pending, confirmed, TFSLC; both "not completed" cleared
    m.step(0, NOW)
    assert _status(m) == 0x2E  # passed: TF cleared, the rest stays for the cycle
    m.start_cycle()
    assert _status(m) == 0x6C  # TFTOC cleared, TNCTOC set; pending kept (the last cycle failed)
    m.step(0, NOW)
    assert _status(m) == 0x2C  # passed this cycle
    m.start_cycle()
    assert _status(m) == 0x68 and m.records[BMS].aging == 1  # a cycle passed: not pending, aging by one
    for _ in range(diag.AGING_CYCLES - 1):
        m.step(0, NOW)
        m.start_cycle()
    assert _status(m) == 0x60 and m.records[BMS].aging == 0  # aged out: no longer confirmed; failed since clear
    m.step(config.FLT_BMS_STALE, NOW)
    assert _status(m) == 0x2F and m.records[BMS].occurrence == 2
    assert m.clear(diag.DTCS[BMS].number) and _status(m) == 0x50 and m.records[BMS].occurrence == 0


def test_a_cycle_in_which_the_test_never_completed_neither_ends_pending_nor_ages(memory):
    m = memory
    m.step(config.FLT_CRC, NOW)  # an event DTC: 32 of 127 after one failed step
    assert _status(m, CRC) == 0x50 and m.fdc[CRC] == 32
    for _ in range(3):
        m.step(config.FLT_CRC, NOW)
    assert _status(m, CRC) == 0x2F and m.records[CRC].snapshot == (3, *NOW)  # the fourth step, time 3
    m.start_cycle()
    m.step(0, NOW)  # -2: not passed yet
    m.start_cycle()
    assert _status(m, CRC) == 0x6D and m.records[CRC].aging == 0  # testFailed kept: the last result


def test_the_snapshot_is_the_first_detection_since_the_last_clear(memory):
    m = memory
    m.step(config.FLT_BMS_STALE, NOW)
    m.step(0, NOW)
    m.step(config.FLT_BMS_STALE, (9,) * 8)
    assert m.records[BMS].snapshot == (0, *NOW) and m.records[BMS].occurrence == 2
    m.clear(0xFFFFFF)
    m.step(config.FLT_BMS_STALE, (9,) * 8)
    assert m.records[BMS].snapshot == (3, *(9,) * 8)


def test_with_dtc_setting_off_no_result_counts_but_the_time_goes_on(memory):
    m = memory
    m.step(config.FLT_BMS_STALE, NOW, setting_on=False)
    assert _status(m) == 0x50 and m.cycle_steps == 1


def test_an_nv_image_restores_the_memory_in_a_new_cycle_and_a_bad_one_is_refused():
    m = DtcMemory()
    m.step(config.FLT_BMS_STALE, NOW)
    image = m.nv_bytes()
    assert len(image) == NV_BYTES and struct.unpack("<I", image[-4:])[0] == zlib.crc32(image[:-4])
    back = DtcMemory.restored(image)
    assert _status(back) == 0x6D and back.records[BMS].snapshot == (0, *NOW)  # TF kept, TFTOC off, TNCTOC on
    for bad, why in [(image[:-1], "bytes"), (b"\0" * 4 + image[4:], "magic"), (image[:-1] + b"\0", "CRC")]:
        with pytest.raises(NvError, match=why):
            DtcMemory.restored(bad)


flags_st = st.sampled_from([0, config.FLT_CRC, config.FLT_BMS_STALE | config.FLT_CRC, config.FLT_INVERTER,
                            ALL_FLAGS]) | st.integers(0, ALL_FLAGS)  # fmt: skip
action = st.one_of(
    st.tuples(st.just("step"), flags_st, st.tuples(*[st.integers(-(2**31), 2**31 - 1)] * 8), st.booleans()),
    st.tuples(st.just("cycle")),
    st.tuples(st.just("clear"), st.sampled_from([0xFFFFFF, 0x123456, *(d.number for d in diag.DTCS)])),
)


@settings(max_examples=150)
@given(st.lists(action, max_size=400))
def test_the_c_dtc_memory_keeps_the_python_models_image_through_any_sequence(vcu_c, actions):
    c, py = CDtc(ctypes.CDLL(str(vcu_c))), DtcMemory()
    assert c.image() == py.nv_bytes()
    for a in actions:
        if a[0] == "step":
            c.step(a[1], a[2], a[3])
            py.step(a[1], a[2], a[3])
        elif a[0] == "cycle":
            c.lib.dtc_start_cycle(c.state)
            py.start_cycle()
        else:
            assert c.lib.dtc_clear(c.state, ctypes.c_uint32(a[1])) == py.clear(a[1])
    assert c.image() == py.nv_bytes()
    restored = CDtc(c.lib)
    image = c.image()
    assert restored.lib.dtc_restore(restored.state, image, ctypes.c_uint32(len(image)))
    assert restored.image() == DtcMemory.restored(image).nv_bytes()


def test_the_c_refuses_an_image_of_another_size_layout_or_crc_and_keeps_its_memory(vcu_c):
    c = CDtc(ctypes.CDLL(str(vcu_c)))
    c.step(config.FLT_BMS_STALE, NOW, True)
    before = c.image()
    for bad in (before[:-1], b"\0" * 4 + before[4:], before[:-1] + bytes([before[-1] ^ 1])):
        assert not c.lib.dtc_restore(c.state, bad, ctypes.c_uint32(len(bad)))
        assert c.image() == before


@settings(max_examples=20)
@given(seed=st.integers(0, 2**16))
def test_the_python_node_and_the_c_ecu_keep_the_same_dtc_memory_through_faulty_traffic(vcu_c, seed):
    from firmware_model.calibration import CALIBRATION
    from firmware_model.config import VDCLINK
    from firmware_model.vcu import Vcu
    from hil.bench.vcu_node import VcuLogic
    from hil.ecu.host_c import CEcuLogic
    from tests.vcu_inputs import frame_steps, lockstep

    python, c = VcuLogic(Vcu(CALIBRATION, VDCLINK)), CEcuLogic(ctypes.CDLL(str(vcu_c)), VDCLINK)
    steps = frame_steps(seed, 300)
    assert lockstep(python, steps) == lockstep(c, steps)
    assert python.dtc_image() == c.dtc_image()
    assert any(r.status & diag.TFSLC for r in DtcMemory.parsed(c.dtc_image()).records)  # the traffic set some
