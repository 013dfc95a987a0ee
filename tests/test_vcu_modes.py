"""The VCU's mode state machine, timeouts and degraded behaviour."""

from __future__ import annotations

import copy
import itertools

from firmware_model import config as c
from firmware_model import lookup
from firmware_model.calibration import CALIBRATION
from firmware_model.io import Inputs
from firmware_model.vcu import Vcu
from tests.vcu_inputs import HEALTHY


def running(strategy: int = c.VDCLINK) -> Vcu:
    vcu = Vcu(CALIBRATION, strategy)
    for _ in range(c.RECOVERY_TICKS + 5):
        vcu.step(HEALTHY)
    return vcu


def without(bit: int, **changes) -> Inputs:
    inp = copy.deepcopy(HEALTHY)
    inp.rx_fresh &= ~(1 << bit)
    for k, v in changes.items():
        setattr(inp, k, v)
    return inp


def test_vcu_starts_in_safe_with_zero_torque_and_reaches_normal_after_the_recovery_run():
    vcu = Vcu(CALIBRATION, c.VDCLINK)
    first = vcu.step(HEALTHY)
    assert first.vcu_mode == c.SAFE and first.setpoint == [0, 0, 0, 0]
    modes = [first.vcu_mode] + [vcu.step(HEALTHY).vcu_mode for _ in range(c.RECOVERY_TICKS)]
    assert modes[c.RECOVERY_TICKS - 2] == c.SAFE and modes[c.RECOVERY_TICKS - 1] == c.NORMAL


def test_stale_driver_demand_goes_safe_after_its_timeout_and_ramps_torque_to_zero():
    vcu = running()
    before = vcu.step(HEALTHY).setpoint
    assert min(before) > 0
    modes, setpoints = [], []
    for _ in range(40):
        out = vcu.step(without(c.RX_DRIVER))
        modes.append(out.vcu_mode)
        setpoints.append(out.setpoint)
    timeout = c.TIMEOUT_TICKS[c.RX_DRIVER]
    assert modes[timeout - 1] == c.NORMAL and modes[timeout] == c.SAFE  # stale after `timeout` missed steps
    steps = [max(abs(a - b) for a, b in zip(p, q, strict=True)) for p, q in itertools.pairwise(setpoints)]
    assert max(steps[timeout:]) <= 500  # 5 Nm: its peak to zero in 250 ms, in hundreds of counts
    assert setpoints[-1] == [0, 0, 0, 0]
    assert out.fault_flags & c.FLT_DRIVER_STALE and out.cmd_mode == c.CMD_SAFE_STOP


def test_stale_bms_status_degrades_to_a_uniform_derated_split_at_the_fallback_voltage():
    vcu = running()
    for _ in range(10):
        out = vcu.step(without(c.RX_BMS))
    assert out.vcu_mode == c.DEGRADED and out.vdc_used == CALIBRATION.vdc_fallback_raw
    assert abs(out.setpoint[0] - out.setpoint[2]) <= 1  # gamma = 0.5, to the truncation of T/2
    assert out.fault_flags & c.FLT_BMS_STALE


def test_a_bms_status_missing_for_one_step_puts_the_limits_at_the_fallback_voltage_for_that_step():
    """An older V_dc may be above the link's present voltage (it sags as current rises), so the torque limits
    come from the pack floor until BMS_STATUS arrives again; the mode stays NORMAL (not yet stale)."""
    vcu = running()
    assert vcu.step(HEALTHY).vdc_used == HEALTHY.bms_voltage
    missing = vcu.step(without(c.RX_BMS))
    assert missing.vdc_used == CALIBRATION.vdc_fallback_raw and missing.vcu_mode == c.NORMAL
    assert vcu.step(HEALTHY).vdc_used == HEALTHY.bms_voltage


def test_a_bms_voltage_off_its_own_soc_and_current_degrades_to_the_fallback_voltage_and_recovers():
    vcu = running()
    expected = lookup.expected_vdc_raw(CALIBRATION, HEALTHY.bms_current, HEALTHY.bms_soc)  # OCV(SOC) - R I
    near = vcu.step(without(99, bms_voltage=expected + CALIBRATION.vdc_plausibility_raw))
    assert near.vcu_mode == c.NORMAL and near.vdc_used == expected + CALIBRATION.vdc_plausibility_raw
    high = vcu.step(without(99, bms_voltage=expected + CALIBRATION.vdc_plausibility_raw + 1))
    assert high.fault_flags & c.FLT_VDC_PLAUSIBILITY and high.vcu_mode == c.DEGRADED
    assert high.vdc_used == CALIBRATION.vdc_fallback_raw
    # discharging 200 A through the pack's resistance lowers the plausible voltage with it (Eq. 25)
    sagging = vcu.step(
        without(99, bms_current=2000, bms_voltage=lookup.expected_vdc_raw(CALIBRATION, 2000, HEALTHY.bms_soc))
    )
    assert not sagging.fault_flags & c.FLT_VDC_PLAUSIBILITY
    modes = [vcu.step(HEALTHY).vcu_mode for _ in range(c.RECOVERY_TICKS)]
    assert modes[-1] == c.NORMAL


def test_one_faulted_inverter_degrades_and_two_go_safe():
    vcu = running()
    one = vcu.step(without(99, inv_state=[3, 2, 2, 2]))
    assert one.vcu_mode == c.DEGRADED and one.fault_flags & c.FLT_INVERTER
    two = vcu.step(without(99, inv_state=[3, 3, 2, 2]))
    assert two.vcu_mode == c.SAFE


def test_a_wheel_speed_far_from_the_others_is_flagged_and_degrades():
    out = running().step(without(99, inv_speed=[4000, 4000, 4000, 4000 + c.SPEED_TOLERANCE_RAW + 1]))
    assert out.vcu_mode == c.DEGRADED and out.fault_flags & c.FLT_SPEED_PLAUSIBILITY


def test_an_out_of_range_frame_is_ignored_and_flagged():
    vcu = running()
    good = vcu.step(HEALTHY)
    bad = vcu.step(without(99, drv_torque=40000))
    assert bad.fault_flags & c.FLT_RANGE and bad.setpoint == good.setpoint  # the last valid demand is kept


def test_mode_returns_to_normal_only_after_the_recovery_run_of_healthy_steps():
    vcu = running()
    vcu.step(without(99, inv_state=[3, 2, 2, 2]))
    modes = [vcu.step(HEALTHY).vcu_mode for _ in range(c.RECOVERY_TICKS)]
    assert modes[:-1] == [c.DEGRADED] * (c.RECOVERY_TICKS - 1) and modes[-1] == c.NORMAL


def test_brake_pedal_with_positive_demand_overrides_the_demand():
    vcu = running()
    for _ in range(10):
        out = vcu.step(without(99, drv_brake=c.BRAKE_OVERRIDE_RAW + 1))
    assert out.setpoint == [0, 0, 0, 0] and out.fault_flags & c.FLT_BRAKE_OVERRIDE


def test_setpoints_change_by_at_most_the_rate_limit_per_step():
    vcu = running()
    for _ in range(5):
        vcu.step(without(99, drv_torque=0))
    out = vcu.step(without(99, drv_torque=32000))
    assert max(out.setpoint) == 2500  # 25 Nm: 0 to the shuttle's 128 Nm peak in 50 ms, in hundreds of counts


def test_neutral_gives_no_torque_and_disables_the_inverters():
    vcu = running()
    for _ in range(10):
        out = vcu.step(without(99, drv_mode=0))
    assert out.setpoint == [0, 0, 0, 0] and out.enable == 0 and out.cmd_mode == c.CMD_OFF
