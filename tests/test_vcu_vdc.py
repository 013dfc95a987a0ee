"""V_dc in the VCU against Eq. 25-26 written out: the plausibility band around OCV(SOC) - R I, and the reading
lowered by R times the current's rise since it was taken (a BMS_STATUS that came late in sequence)."""

from __future__ import annotations

import dataclasses
import itertools

import pytest

from firmware_model import config as c
from firmware_model.calibration import CALIBRATION
from tests.vcu_inputs import HEALTHY, in_normal, plausible_current

RECOVERY = 20  # healthy steps in a row before a better mode (200 ms)


def _with(**changes):
    return dataclasses.replace(HEALTHY, **changes)


def _normal(make, strategy: int = c.VDCLINK):
    return in_normal(make, strategy)


def test_the_vdc_plausibility_band_is_3_v_either_side_of_ocv_less_the_ir_drop(make):
    """Eq. 25-26 written out: at a SOC on an OCV node, V_dc is plausible within 300 raw (3 V) of the node's
    voltage less R I, R I = current * ir_drop_q16 / 2^16 truncated toward zero (C division), for currents
    across BMS_STATUS's range; 301 raw off is not."""
    soc, ocv = CALIBRATION.ocv_soc_raw[3], CALIBRATION.ocv_v_raw[3]
    vcu = _normal(make)
    for current in range(-15000, 15001, 149):
        product = current * CALIBRATION.ir_drop_q16
        drop = abs(product) // (1 << 16) * (1 if product >= 0 else -1)
        for off, plausible in ((-300, True), (300, True), (-301, False), (301, False)):
            out = vcu.step(_with(bms_voltage=ocv - drop + off, bms_current=current, bms_soc=soc))
            assert bool(out.fault_flags & c.FLT_VDC_PLAUSIBILITY) != plausible, (current, off)


R_OHM = 0.010  # the pack's internal resistance (plant.params Battery; README: 10 vs 20 mOhm)
AUX_AT_FLOOR_A = 400.0 / 70.0  # the auxiliary 400 W at the 70 V floor


@pytest.mark.parametrize(
    ("vdc_v", "soc_raw", "inverter_a"),
    [
        (78.39, 2000, 166.5),  # 366 A at the reading, 666 A now: a torque step after it
        (82.00, 5000, 175.6),  # 690 A at the reading, 12.5 A more now
        (78.39, 2000, 88.0),  # the current fell: the reading stands
        (111.00, 10000, 300.0),  # charging 300 A at the reading, 1200 A out now: the rise is held to 1500 A
    ],
)
def test_the_vdc_for_the_limits_is_the_bms_reading_lowered_by_r_times_the_current_risen_since(
    make, vdc_v, soc_raw, inverter_a
):
    """Eq. 25 written out: a BMS_STATUS reading older than the inverters' currents (a frame that came late in
    sequence, which E2E cannot tell) is lowered by R times the rise of the current since: the four inverters'
    DC currents and the auxiliary load at the floor, against the BMS's own current; a rise beyond
    Bms_PackCurrent's 1500 A counts as 1500 A. The firmware truncates the rise to 0.1 A and the sag to
    0.01 V, so it may stand up to 0.02 V above the figure, never below."""
    vdc_raw = round(vdc_v * 100)
    bms_da = plausible_current(vdc_raw, soc_raw)  # a reading plausible for its own current and SOC
    inp = _with(bms_voltage=vdc_raw, bms_current=bms_da, bms_soc=soc_raw, inv_current=[round(inverter_a * 100)] * 4)
    vcu = make(c.VDCLINK)
    for _ in range(RECOVERY + 2):
        out = vcu.step(inp)
    assert out.vcu_mode == c.NORMAL and not out.fault_flags & c.FLT_VDC_PLAUSIBILITY
    rise_a = 4 * inverter_a + AUX_AT_FLOOR_A - bms_da / 10
    expected_v = vdc_v - R_OHM * min(rise_a, 1500.0) if rise_a > 0 else vdc_v
    assert expected_v - 1e-9 <= out.vdc_used / 100 <= expected_v + 0.02 + 1e-9, (out.vdc_used, expected_v)


def _segment_points() -> list[int]:
    nodes = CALIBRATION.ocv_soc_raw
    inner = [n + (m - n) * f // 4 for n, m in itertools.pairwise(nodes) for f in (1, 2, 3)]
    return [0, *nodes, *inner, nodes[-1] + 1]


@pytest.mark.parametrize("soc_raw", _segment_points())
def test_the_firmwares_ocv_is_the_packs_ocv_curve_on_every_segment(soc_raw):
    """lookup.ocv_raw against the plant's float OCV (`plant.battery`, the physics): within one count of 0.01 V
    (the division truncates) at the nodes, a quarter, half and three quarters into every segment, and beyond
    both ends (flat)."""
    from firmware_model import lookup
    from plant.battery import BatteryModel
    from plant.params import DEFAULT

    want = BatteryModel(DEFAULT.battery).ocv_v(min(soc_raw, 10000) / 10000) * 100
    assert abs(lookup.ocv_raw(CALIBRATION, soc_raw) - want) <= 1.0 + 1e-9


@pytest.mark.parametrize(("vdc_offset_raw", "counts"), [(-300, 0), (-1, 0), (0, 0), (1, 1), (2, 2), (511, 511)])
def test_the_torque_limit_is_linear_in_vdc_from_the_tables_first_node(vdc_offset_raw, counts):
    """Below the V_dc axis's first node the limit is held at that node; above it, linear to the raw count: a
    calibration whose motoring limit rises 512 counts per V_dc cell (one per raw 0.01 V) and is flat in speed."""
    from firmware_model import lookup

    f = CALIBRATION.fmt
    stride = f.vdc_cells + 1
    ramp = tuple(1000 + 512 * (n % stride) for n in range((f.speed_cells + 1) * stride))
    cal = CALIBRATION._replace(motoring_limit=ramp, generating_limit=ramp)
    motoring, generating = lookup.torque_limits(cal, 1 << f.speed_shift, f.vdc_origin_raw + vdc_offset_raw)
    assert motoring == generating == 1000 + counts
