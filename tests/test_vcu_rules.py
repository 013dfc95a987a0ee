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
    assert optimal_gamma(default_map(DEFAULT).at(2000.0, 82.0), shaft_nm, idle_paper=True)[0] == 0.0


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
