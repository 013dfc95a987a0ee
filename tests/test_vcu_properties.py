"""Properties of the fixed-point VCU for any input in range (hypothesis)."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_model import allocation, lookup
from firmware_model.calibration import CALIBRATION as CAL
from firmware_model.config import NORMAL, VDCLINK
from firmware_model.vcu import Vcu
from tests import float_mirror
from tests.vcu_inputs import SEEDED_SEQUENCES, SEQUENCES, normal_driving

SPEED = st.integers(0, 18000)  # 0.25 rpm: 0 .. 4500 rpm
VDC = st.integers(6600, 11600)
POWER = st.integers(0, 20000)

# Bound of |fixed - float| per setpoint, in 0.01 Nm, from the Q formats:
#  total demand T: drive_to_shaft_q14 is within 0.5/2^14 of the exact ratio, so over |D| <= 32000 raw
#    the product is off by < 1 LSB, plus < 1 LSB of truncation: |dT| < 2;
#  limit: three truncating divisions in the bilinear interpolation: |dL| < 3, so |d(4L)| < 12 and,
#    after the clamp T <= 4L, |dT| < 12;
#  rear = T (200 - g) / 400, truncated, then <= L: |dR| < 12/2 + 1 = 7;
#  front = T/2 - rear: |dF| < 12/2 + 1 + 7 = 14;
#  power cap P k / n: k is within 0.5 of the exact 100 eta 120/pi (~ 3237, 1.6e-4 relative), one
#    truncation; the scaling F cap / (2F + 2R) adds two truncations and carries the relative error of
#    cap and of the sum: 14 + 2 + 1.6e-4 * 12728 * 2 < 21.
# Braking is bounded the same way (share Q14, slope Q28: < 1 LSB each).
BOUND_LSB = 21


@settings(max_examples=2000, deadline=None)
@given(st.integers(1, 32000), SPEED, VDC, POWER, st.sampled_from([0, 1, 2]))
def test_traction_setpoints_are_within_the_derived_bound_of_the_float_controller(demand, speed, vdc, power, strategy):
    motoring, _ = lookup.torque_limits(CAL, speed, vdc)
    gamma = lookup.gamma_raw(CAL, strategy, speed, vdc, demand)
    fixed = allocation.traction(CAL, demand, gamma, motoring, power, speed)
    mot_f, _ = float_mirror.limits(CAL, speed, vdc)
    front, rear = float_mirror.traction(demand, gamma, mot_f, power, speed)
    assert abs(fixed.front - front) < BOUND_LSB
    assert abs(fixed.rear - rear) < BOUND_LSB


@settings(max_examples=2000, deadline=None)
@given(st.integers(-32000, -1), st.integers(1, 18000), VDC, POWER)
def test_braking_setpoints_are_within_the_derived_bound_of_the_float_controller(demand, speed, vdc, power):
    _, generating = lookup.torque_limits(CAL, speed, vdc)
    fixed = allocation.braking(CAL, demand, generating, power, speed)
    _, gen_f = float_mirror.limits(CAL, speed, vdc)
    front, rear = float_mirror.braking(demand, gen_f, power, speed)
    assert abs(fixed.front - front) < BOUND_LSB
    assert abs(fixed.rear - rear) < BOUND_LSB


@settings(max_examples=2000, deadline=None)
@given(st.integers(-32000, 32000), SPEED, VDC, POWER, st.sampled_from([0, 1, 2]))
def test_the_four_setpoints_sum_to_the_demand_unless_a_limit_binds(demand, speed, vdc, power, strategy):
    """Whether a limit binds is judged by the float mirror with every limit tightened by the derived bound (a
    limit that holds with room to spare cannot bind in the fixed point): then the sum is the demand to one LSB."""
    motoring, generating = lookup.torque_limits(CAL, speed, vdc)
    mot_f, gen_f = float_mirror.limits(CAL, speed, vdc)
    room = 1.0 - 1e-3  # the power cap's relative bound (k within 1.6e-4, the truncations), with room
    if demand > 0:
        gamma = lookup.gamma_raw(CAL, strategy, speed, vdc, demand)
        split = allocation.traction(CAL, demand, gamma, motoring, power, speed)
        total = demand * CAL.drive_to_shaft_q14 // (1 << 14)
        tight = float_mirror.traction(demand, gamma, mot_f - BOUND_LSB, int(power * room) - 1, speed)
        free = float_mirror.traction(demand, gamma, math.inf, 10**9, speed)
    elif demand < 0:
        split = allocation.braking(CAL, demand, generating, power, speed)
        total = -(-demand * CAL.brake_to_shaft_q14 // (1 << 14))
        tight = float_mirror.braking(demand, gen_f - BOUND_LSB, int(power * room) - 1, speed)
        free = float_mirror.braking(demand, math.inf, 10**9, speed)
    else:
        return
    unbound = abs(sum(tight) - sum(free)) <= 1e-9 * abs(sum(free))  # tightened, the float split still gives it all
    assert abs(2 * (split.front + split.rear)) <= abs(total) + 1
    if unbound:
        assert abs(2 * (split.front + split.rear) - total) <= 1  # one LSB: T/2 truncated


def _within_limits(sequence, strategy: int) -> None:
    vcu = Vcu(CAL, strategy)
    peak_motoring, peak_generating = max(CAL.motoring_limit), max(CAL.generating_limit)
    for inp in sequence:
        out = vcu.step(inp)
        assert 0 <= out.gamma <= 100
        assert out.vcu_mode in (0, 1, 2)
        assert all(-peak_generating <= v <= peak_motoring for v in out.setpoint)


@settings(max_examples=200, deadline=None)
@given(SEQUENCES, st.sampled_from([0, 1, 2]))
def test_any_drawn_input_sequence_keeps_setpoints_within_limits_and_gamma_in_range(sequence, strategy):
    """Also: no intermediate leaves int32 (the model raises Int32OverflowError where C would overflow)."""
    _within_limits(sequence, strategy)


@settings(max_examples=1000, deadline=None)
@given(SEEDED_SEQUENCES, st.sampled_from([0, 1, 2]))
def test_seeded_input_sequences_keep_setpoints_within_limits_and_gamma_in_range(sequence, strategy):
    _within_limits(sequence, strategy)


@settings(max_examples=2000, deadline=None)
@given(normal_driving(st.integers(-32000, 32000), SPEED), st.sampled_from([0, 1, 2]))
def test_setpoints_never_exceed_the_limits_at_the_speed_and_voltage_used(inp, strategy):
    vcu = Vcu(CAL, strategy)
    for _ in range(25):  # through the start-up recovery into NORMAL
        out = vcu.step(inp)
    assert out.vcu_mode == NORMAL
    motoring, generating = lookup.torque_limits(CAL, inp.inv_speed[0], out.vdc_used)
    assert all(-generating <= v <= motoring for v in out.setpoint)


def test_the_vdclink_table_takes_gamma_zero_at_light_load_and_one_half_at_high_load():
    light = lookup.gamma_raw(CAL, VDCLINK, 8000, 8200, 1000)  # 2000 rpm, 82 V, 250 Nm wheel
    heavy = lookup.gamma_raw(CAL, VDCLINK, 8000, 8200, 16000)  # 4000 Nm wheel
    assert (light, heavy) == (0, 100)


@settings(max_examples=2000, deadline=None)
@given(normal_driving(st.integers(1, 64), SPEED), st.sampled_from([0, 1, 2]))
def test_reported_gamma_stays_within_its_dbc_range_at_the_smallest_demands(inp, strategy):
    """Found by the HIL: at a demand of a few counts the truncated split put the front one count above the rear."""
    vcu = Vcu(CAL, strategy)
    for _ in range(25):
        out = vcu.step(inp)
    assert 0 <= out.gamma <= 100
