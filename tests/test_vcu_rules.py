"""Rules of the VCU the mutation run of the Python firmware found held by no test of its own (Python and C):
the strategy's split in NORMAL against the uniform one in DEGRADED, no regeneration at standstill, and a
message whose frames are all out of range going stale."""

from __future__ import annotations

import dataclasses

import pytest

from firmware_model import config as c
from tests.vcu_inputs import HEALTHY, in_normal

# 2000 rpm (raw 8000) at 82 V asking 800 Nm at the wheels (raw 3200): below the 1152 Nm where gamma_opt steps
# from 0 to 0.5 (README, Fig. 11): the optimised strategies put it all on the rear motors.
LOW_DEMAND = dataclasses.replace(HEALTHY, inv_speed=[8000] * 4, drv_torque=3200)
SETTLE = 10  # steps for the setpoints to ramp to their targets (25 Nm a step)


def _steps(vcu, inp, n: int):
    for _ in range(n):
        out = vcu.step(inp)
    return out


def test_the_design_point_is_where_the_optimiser_puts_the_demand_on_the_rear():
    """The oracle of the next test, from the plant's optimiser (Eq. 24) rather than the firmware's tables."""
    from plant.maps import default_map
    from plant.params import DEFAULT
    from plant.split import optimal_gamma

    dl = DEFAULT.driveline
    shaft_nm = 800.0 / (dl.gear_ratio * dl.gear_efficiency)
    assert optimal_gamma(default_map(DEFAULT).at(2000.0, 82.0), shaft_nm, 2, idle_paper=True)[0] == 0.0


@pytest.mark.parametrize(("strategy", "gamma"), [(c.VDCLINK, 0), (c.VNORM, 0), (c.UNIFORM, 100)])
def test_normal_splits_by_its_strategy_and_degraded_evenly(make, strategy, gamma):
    vcu = in_normal(make, strategy)
    out = _steps(vcu, LOW_DEMAND, SETTLE)
    assert out.vcu_mode == c.NORMAL and out.gamma == gamma
    front, rear = out.setpoint[0], out.setpoint[2]
    assert (front == 0 and rear > 0) if gamma == 0 else (abs(front - rear) <= 1 and rear > 0)  # T/2 truncated
    one_faulted = dataclasses.replace(LOW_DEMAND, inv_state=[2, 2, 2, 3])  # DEGRADED: the uniform split
    out = _steps(vcu, one_faulted, SETTLE)
    assert out.vcu_mode == c.DEGRADED and out.gamma == 100
    assert out.setpoint[2] > 0 and abs(out.setpoint[0] - out.setpoint[2]) <= 1


@pytest.mark.parametrize(("speed_raw", "regenerates"), [(0, False), (1, True), (4, True)])
def test_braking_regenerates_at_any_speed_but_standstill(make, speed_raw, regenerates):
    """A braking demand at 0 rpm asks no torque (the friction brakes hold); from 0.25 rpm on it regenerates."""
    vcu = in_normal(make, c.VDCLINK)
    braking = dataclasses.replace(HEALTHY, inv_speed=[speed_raw] * 4, drv_torque=-2000)
    out = _steps(vcu, braking, SETTLE)
    assert all(v < 0 for v in out.setpoint) if regenerates else out.setpoint == [0, 0, 0, 0]


def test_a_message_whose_every_frame_is_out_of_range_goes_stale_after_its_timeout(make):
    """BMS_STATUS at 100.01 % SOC each step: flagged out of range at once, stale on the 4th step (its 3-step
    timeout), and the VCU DEGRADED as for a silent BMS."""
    vcu = in_normal(make, c.VDCLINK)
    bad = dataclasses.replace(HEALTHY, bms_soc=10001)
    outs = [vcu.step(bad) for _ in range(4)]
    assert all(o.fault_flags & c.FLT_RANGE for o in outs)
    assert [bool(o.fault_flags & c.FLT_BMS_STALE) for o in outs] == [False, False, False, True]
    assert outs[-1].vcu_mode == c.DEGRADED


# 1000 rpm (raw 4000) asking 5000 Nm at the wheels: each motor at its 117 Nm limit; then 3000 rpm, where the
# limit is 38 Nm, more than one 25 Nm ramp step below. Braking the same way against the generating limit.
FLAT_OUT = dataclasses.replace(HEALTHY, drv_torque=20000, lim_discharge_power=20000, lim_charge_power=20000)


@pytest.mark.parametrize("demand", [20000, -20000])
def test_a_limit_that_falls_faster_than_the_ramp_holds_the_setpoints_under_it_at_once(make, demand):
    """The ramp may leave a setpoint above a limit that fell since the last step: the limit comes last."""
    from firmware_model.calibration import CALIBRATION
    from tests import float_mirror

    vcu = in_normal(make, c.VDCLINK)
    slow = dataclasses.replace(FLAT_OUT, drv_torque=demand)
    held = _steps(vcu, slow, SETTLE)
    fast = dataclasses.replace(slow, inv_speed=[12000] * 4)
    out = vcu.step(fast)
    motoring, generating = float_mirror.limits(CALIBRATION, 12000, out.vdc_used)
    assert max(abs(v) for v in held.setpoint) > (motoring if demand > 0 else generating) + 2500  # past one ramp
    assert all(-generating - 3 <= v <= motoring + 3 for v in out.setpoint), (out.setpoint, motoring, generating)


def test_the_inverters_are_enabled_when_the_driver_is_ready_in_drive_even_at_zero_torque(make):
    """TrqCmd_Enable (the DBC: 1, the inverter may produce torque): while torque is commanded, and while the
    driver is ready in DRIVE outside SAFE; else 0 with TrqCmd_Mode OFF."""
    vcu = in_normal(make, c.VDCLINK)
    ready = _steps(vcu, dataclasses.replace(HEALTHY, drv_torque=0, inv_speed=[0] * 4), 3)
    assert ready.setpoint == [0, 0, 0, 0] and (ready.enable, ready.cmd_mode) == (1, c.CMD_TORQUE)
    not_ready = _steps(vcu, dataclasses.replace(HEALTHY, drv_torque=0, drv_ready=0, inv_speed=[0] * 4), 3)
    assert not_ready.setpoint == [0, 0, 0, 0] and (not_ready.enable, not_ready.cmd_mode) == (0, c.CMD_OFF)
    neutral = _steps(vcu, dataclasses.replace(HEALTHY, drv_torque=0, drv_mode=0, inv_speed=[0] * 4), 3)
    assert neutral.setpoint == [0, 0, 0, 0] and (neutral.enable, neutral.cmd_mode) == (0, c.CMD_OFF)


def test_in_safe_the_inverters_stay_enabled_until_the_setpoints_have_ramped_to_zero(make):
    vcu = in_normal(make, c.VDCLINK)
    driving = _steps(vcu, HEALTHY, SETTLE)
    assert min(driving.setpoint) > 0
    silent_driver = dataclasses.replace(HEALTHY, rx_fresh=HEALTHY.rx_fresh & ~(1 << c.RX_DRIVER))
    outs = [vcu.step(silent_driver) for _ in range(60)]
    safe = [o for o in outs if o.vcu_mode == c.SAFE]
    assert safe and all(o.cmd_mode == c.CMD_SAFE_STOP for o in safe)
    for o in safe:
        assert o.enable == (1 if any(o.setpoint) else 0), o.setpoint
    assert any(any(o.setpoint) for o in safe) and safe[-1].setpoint == [0, 0, 0, 0]


@pytest.mark.parametrize(
    ("speed_raw", "demand_raw"),
    [(1200, 3200), (8000, 1), (8000, 3200), (4000, 20000)],  # truncation below the table's 0.49; 0.01 Nm all rear
)
def test_the_reported_gamma_is_the_front_share_of_the_applied_torque_to_its_lsb(make, speed_raw, demand_raw):
    """Vcu_Gamma (the DBC: the front share of the traction torque applied, 0.005 steps), read against the
    settled setpoints: gamma * 0.005 <= front / (front + rear) < (gamma + 1) * 0.005, or 0.5 when the front
    carries at least half (the share is at most 0.5 by design)."""
    from fractions import Fraction

    vcu = in_normal(make, c.VDCLINK)
    inp = dataclasses.replace(FLAT_OUT, inv_speed=[speed_raw] * 4, drv_torque=demand_raw)
    out = _steps(vcu, inp, 2 * SETTLE)
    assert _steps(vcu, inp, 1).setpoint == out.setpoint  # settled: the setpoints are the split
    front, rear = out.setpoint[0], out.setpoint[2]
    assert front + rear > 0
    share = Fraction(front, front + rear)
    if share >= Fraction(1, 2):
        assert out.gamma == 100
    else:
        assert Fraction(out.gamma, 200) <= share < Fraction(out.gamma + 1, 200), (out.gamma, front, rear)
