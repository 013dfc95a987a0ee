"""The VCU's mode machine, ramps and derating against the design, written out as tables of cases.

The expected sequences are not computed by a second model: they are the design's rules (firmware_model/vcu.py's
docstring, the README's VCU section) spelled out by hand with the design's figures as literals: a worse mode at
once, a better one after 20 steps in a row that ask for it (200 ms); setpoints move 25 Nm a step (2500 raw) in
NORMAL and DEGRADED, 5 Nm (500 raw) in SAFE; DEGRADED and SAFE halve the torque limits.
"""

from __future__ import annotations

import copy
import math

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from firmware_model import config as c
from firmware_model.calibration import CALIBRATION
from firmware_model.io import Inputs
from firmware_model.vcu import Vcu
from tests.vcu_inputs import HEALTHY, in_normal, plausible_current

RECOVERY = 20  # healthy steps in a row before a better mode (200 ms)
RAMP = 2500  # 25 Nm a step, NORMAL and DEGRADED
SAFE_RAMP = 500  # 5 Nm a step, SAFE
N, D, S = "N", "D", "S"


def _with(**changes) -> Inputs:
    inp = copy.deepcopy(HEALTHY)
    for name, value in changes.items():
        setattr(inp, name, value)
    return inp


KINDS = {
    "H": HEALTHY,  # asks NORMAL
    "F1": _with(inv_state=[2, 2, 2, 3]),  # one inverter reports FAULT: asks DEGRADED
    "F2": _with(inv_state=[2, 2, 3, 3]),  # two: asks SAFE
    "I": _with(inv_speed=[4000, 4000, 4000, 5000]),  # a wheel 250 rpm off the median: asks DEGRADED
    "slow 200": _with(inv_speed=[4000, 4000, 4000, 3200]),  # the median is 4000 (the middle two)
    "slow 200.25": _with(inv_speed=[4000, 4000, 4000, 3199]),
    "fast 200": _with(inv_speed=[4000, 4000, 4000, 4800]),
    "fast 200.25": _with(inv_speed=[4000, 4000, 4000, 4801]),
    "RR silent": _with(rx_fresh=0b0111111),  # no frame from the RR inverter (bits: driver, BMS, limits, FL..RR)
    "RL, RR silent": _with(rx_fresh=0b0011111),
    "driver silent": _with(rx_fresh=0b1111110),
    "BMS silent": _with(rx_fresh=0b1111101),
}


def _expand(runs: list[tuple[str, int]]) -> list[str]:
    return [item for item, count in runs for _ in range(count)]


def _normal(make, strategy: int = c.VDCLINK):
    return in_normal(make, strategy)


MODE_CASES = {
    # name: (start in NORMAL?, inputs, expected mode after each step)
    "start-up": (False, [("H", 20)], [(S, 19), (N, 1)]),
    "degraded then 20 healthy": (True, [("F1", 1), ("H", 20)], [(D, 20), (N, 1)]),
    "recovery interrupted half-way restarts": (True, [("F1", 1), ("H", 10), ("I", 1), ("H", 20)], [(D, 31), (N, 1)]),
    "recovery interrupted at step 19 restarts": (True, [("F1", 1), ("H", 19), ("F1", 1), ("H", 20)], [(D, 40), (N, 1)]),
    "safe then 20 healthy": (True, [("F2", 1), ("H", 20)], [(S, 20), (N, 1)]),
    "safe interrupted restarts": (True, [("F2", 1), ("H", 12), ("F2", 1), ("H", 20)], [(S, 33), (N, 1)]),
    "safe to degraded after 20 asking for it": (True, [("F2", 1), ("F1", 21)], [(S, 20), (D, 2)]),
    "safe to degraded, then 20 healthy to normal": (
        True,
        [("F2", 1), ("F1", 20), ("H", 20)],
        [(S, 20), (D, 20), (N, 1)],
    ),
    "worse at once from degraded": (True, [("F1", 1), ("F2", 1)], [(D, 1), (S, 1)]),
    "normal to safe at once": (True, [("F2", 1)], [(S, 1)]),
    "a degraded step in normal degrades at once": (True, [("H", 3), ("I", 1), ("H", 1)], [(N, 3), (D, 2)]),
    # the plausibility band is 200 rpm (800 raw) either side of the median, inclusive
    "a wheel 200 rpm slow is plausible": (True, [("slow 200", 3)], [(N, 3)]),
    "a wheel 200.25 rpm slow is not": (True, [("slow 200.25", 1)], [(D, 1)]),
    "a wheel 200 rpm fast is plausible": (True, [("fast 200", 3)], [(N, 3)]),
    "a wheel 200.25 rpm fast is not": (True, [("fast 200.25", 1)], [(D, 1)]),
    # a message is stale after more than 3 of its periods without a valid frame: the 4th silent step
    "one inverter silent past its timeout degrades": (True, [("RR silent", 5)], [(N, 3), (D, 2)]),
    "two inverters silent past their timeout: safe": (True, [("RL, RR silent", 5)], [(N, 3), (S, 2)]),
    "the driver silent past its timeout: safe": (True, [("driver silent", 5)], [(N, 3), (S, 2)]),
    "the BMS silent past its timeout degrades": (True, [("BMS silent", 5)], [(N, 3), (D, 2)]),
    "a silent inverter that speaks again recovers after 20": (
        True,
        [("RR silent", 4), ("H", 20)],
        [(N, 3), (D, 20), (N, 1)],
    ),
}


@pytest.mark.parametrize("name", MODE_CASES)
def test_the_mode_follows_the_designs_table_of_cases(make, name):
    start_normal, inputs, expected = MODE_CASES[name]
    vcu = _normal(make) if start_normal else make(c.VDCLINK)
    letter = {c.NORMAL: N, c.DEGRADED: D, c.SAFE: S}
    modes = [letter[vcu.step(KINDS[kind]).vcu_mode] for kind in _expand(inputs)]
    assert modes == _expand(expected)


def _front_left(vcu, inp: Inputs, steps: int) -> list[int]:
    return [vcu.step(inp).setpoint[0] for _ in range(steps)]


def _ramped(start: int, step: int, settle: int, steps: int) -> list[int]:
    """From `start` towards `settle`, at most `step` a step (the design's rate limit)."""
    out, value = [], start
    for _ in range(steps):
        value = min(value + step, settle) if settle > value else max(value - step, settle)
        out.append(value)
    return out


@pytest.mark.parametrize(("mode_kind", "mode"), [("H", c.NORMAL), ("F1", c.DEGRADED)])
def test_a_demand_step_ramps_up_25_nm_a_step_in_normal_and_degraded(make, mode_kind, mode):
    vcu = _normal(make, c.UNIFORM)  # both axles alike (vdclink puts a light load on one axle)
    idle = copy.deepcopy(KINDS[mode_kind])
    idle.drv_torque = 0
    assert [vcu.step(idle).vcu_mode for _ in range(5)][-1] == mode and vcu.step(idle).setpoint[0] == 0
    demand = copy.deepcopy(KINDS[mode_kind])
    demand.drv_torque = 20000  # 5000 Nm at the wheels: far above what the motors give
    got = _front_left(vcu, demand, 30)
    assert got[-1] == got[-2] > 2 * RAMP  # settled at the limit, steps away
    assert got == _ramped(0, RAMP, got[-1], 30)


@pytest.mark.parametrize(("fault_kind", "step"), [("F2", SAFE_RAMP), ("F1", RAMP)])
def test_a_fault_ramps_the_torque_down_5_nm_a_step_in_safe_and_25_in_degraded(make, fault_kind, step):
    vcu = _normal(make, c.UNIFORM)
    cruise = _with(drv_torque=9400)  # 2350 Nm at the wheels: 55 Nm a motor, inside the halved limits (58 Nm)
    held = _front_left(vcu, cruise, 20)[-1]
    assert held > 2 * RAMP
    fault = copy.deepcopy(KINDS[fault_kind])
    fault.drv_torque = 0 if fault_kind == "F1" else cruise.drv_torque  # SAFE asks zero by itself
    assert _front_left(vcu, fault, 14) == _ramped(held, step, 0, 14)


def test_degraded_halves_the_torque_limit_the_setpoint_settles_at(make):
    flat_out = {"drv_torque": 32000, "lim_discharge_power": 20000}  # far above what the motors give
    normal = _normal(make, c.UNIFORM)
    at_limit = _front_left(normal, _with(**flat_out), 40)[-1]
    degraded = _normal(make, c.UNIFORM)
    halved = _front_left(degraded, _with(inv_state=[2, 2, 2, 3], **flat_out), 40)[-1]
    assert degraded.step(_with(inv_state=[2, 2, 2, 3], **flat_out)).vcu_mode == c.DEGRADED
    assert halved == at_limit * 8192 // 16384  # Q14 0.5, truncated


@pytest.mark.parametrize("strategy", [-1, 3, 255, True, 1.0, None])
def test_an_unknown_strategy_is_refused_naming_it_and_the_choices(strategy):
    with pytest.raises(ValueError) as refused:
        Vcu(CALIBRATION, strategy)
    assert str(refused.value) == f"unknown strategy {strategy!r} (choose from 0 uniform, 1 vnorm, 2 vdclink)"


@pytest.mark.parametrize("strategy", [-1, 3, 1 << 20])
def test_the_c_refuses_an_unknown_strategy_too(vcu_c, strategy):
    import ctypes

    from hil.ecu.host_c import CEcuLogic, CVcu

    with pytest.raises(ValueError, match="unknown strategy"):
        CVcu(vcu_c, strategy)  # vcu_init
    with pytest.raises(ValueError, match="unknown strategy"):
        CEcuLogic(ctypes.CDLL(str(vcu_c)), strategy)  # ecu_init


@settings(max_examples=500, deadline=None)
@given(
    st.integers(0, 40), st.integers(0, 18000), st.integers(6600, 11600), st.integers(1, 32000),
    st.integers(0, 100),
)  # fmt: skip
def test_no_traction_at_any_speed_when_the_bms_gives_no_more_than_the_auxiliary_load(
    discharge_raw, speed, vdc, demand, gamma
):
    """The design's rule (README, Bad input): BmsLim_DischargePower of at most 400 W (40 counts of 10 W, the
    auxiliary load) leaves nothing for traction, at a standstill too (where the power cap is not computed)."""
    from firmware_model import allocation, lookup

    motoring, _ = lookup.torque_limits(CALIBRATION, speed, vdc)
    split = allocation.traction(CALIBRATION, demand, gamma, motoring, discharge_raw, speed)
    assert (split.front, split.rear) == (0, 0)


def _plausible(vdc_raw: int, soc_raw: int = 10000) -> Inputs:
    """HEALTHY at this V_dc, with the BMS current that makes it plausible (OCV(SOC) - R I, Eq. 25-26)."""
    from firmware_model import lookup

    current = plausible_current(vdc_raw, soc_raw)
    assert lookup.vdc_plausible(CALIBRATION, vdc_raw, current, soc_raw)
    return _with(bms_voltage=vdc_raw, bms_current=current, bms_soc=soc_raw)


def _settled(vcu, inp: Inputs):
    for _ in range(RECOVERY + 15):  # into NORMAL, then the setpoints ramped to where they settle
        out = vcu.step(inp)
    assert out.vcu_mode == c.NORMAL
    return out.as_tuple()[:-1]  # all but the V_dc reported


_FMT = CALIBRATION.fmt
VDC_TOP_RAW = _FMT.vdc_origin_raw + (_FMT.vdc_cells << _FMT.vdc_shift)  # the tables' last V_dc node (114.08 V)
DEMAND_TOP_RAW = _FMT.demand_cells << _FMT.demand_shift  # where the γ tables' demand cells end (5504 Nm)
SPEED_TOP_RAW = _FMT.speed_cells << _FMT.speed_shift  # where the limit tables' speed nodes end (4480 rpm)
MAX_SPEED_RAW = CALIBRATION.max_speed_raw  # no traction from here (4400 rpm)
STRATEGIES = st.sampled_from([c.VNORM, c.VDCLINK])
DEMANDS = st.integers(-32000, 32000).filter(bool)
# `make` is a factory, the same for every example: each example makes its own VCUs
ABOVE = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def _same_above_the_top(make, strategy: int, at_top: Inputs, beyond: Inputs) -> None:
    """The design holds a table's last cell or node above its range: nothing is read beyond the table, and
    the outputs equal those at its top (but the V_dc reported)."""
    assert _settled(make(strategy), beyond) == _settled(make(strategy), at_top)


@ABOVE
@given(strategy=STRATEGIES, speed=st.integers(0, MAX_SPEED_RAW - 1), demand=DEMANDS,
       above=st.integers(1, 800))  # fmt: skip
def test_a_vdc_above_the_tables_gives_what_their_last_node_gives(make, strategy, speed, demand, above):
    """A full pack and a charging current make a V_dc above 114 V plausible (Eq. 25-26)."""
    top = _plausible(VDC_TOP_RAW)
    beyond = _plausible(VDC_TOP_RAW + above)
    for inp in (top, beyond):
        inp.drv_torque, inp.inv_speed, inp.lim_charge_power = demand, [speed] * 4, 20000
    _same_above_the_top(make, strategy, top, beyond)


@pytest.mark.parametrize("strategy", [c.VNORM, c.VDCLINK], ids=["vnorm", "vdclink"])
def test_in_every_gamma_cell_a_vdc_above_the_tables_gets_the_gamma_of_their_last_cell(make, strategy):
    """Every speed cell and every other demand cell, one step each (the reported γ is that step's split): at the
    tables' last V_dc node and 2.56 V above it, the γ of the last V_dc cell (0.01 V below that node)."""
    cells = [((i << _FMT.speed_shift) + 256, (k << _FMT.demand_shift) + 256)
             for i in range(_FMT.speed_cells - 1) for k in range(1, _FMT.demand_cells, 2)]  # fmt: skip
    gammas = []
    for vdc in (VDC_TOP_RAW - 1, VDC_TOP_RAW, VDC_TOP_RAW + 256):
        vcu, inputs = make(strategy), []
        for speed, demand in cells:
            inp = _plausible(vdc)
            inp.inv_speed, inp.drv_torque, inp.lim_discharge_power = [speed] * 4, demand, 20000
            inputs.append(inp)
        _settled(vcu, inputs[0])
        gammas.append([vcu.step(inp).gamma for inp in inputs])
    assert gammas[1] == gammas[0] and gammas[2] == gammas[0]


@ABOVE
@given(strategy=STRATEGIES, speed=st.integers(0, MAX_SPEED_RAW - 1), soc=st.integers(0, 10000),
       sag=st.integers(-1400, 1400), demand=st.integers(DEMAND_TOP_RAW, 32000))  # fmt: skip
def test_a_demand_above_the_gamma_tables_gives_what_their_last_cell_gives(make, strategy, speed, soc, sag, demand):
    """Past the last demand cell (5504 Nm at the wheels) the four motors are at their limits either way."""
    from firmware_model import lookup

    top, beyond = (_plausible(lookup.ocv_raw(CALIBRATION, soc) - sag, soc) for _ in range(2))
    top.drv_torque, beyond.drv_torque = DEMAND_TOP_RAW - 1, demand
    for inp in (top, beyond):
        inp.inv_speed = [speed] * 4
    _same_above_the_top(make, strategy, top, beyond)


@ABOVE
@given(strategy=STRATEGIES, braking=st.integers(-32000, -1), above=st.integers(1, 1024))
def test_braking_above_the_limit_tables_speed_gives_what_their_last_node_gives(make, strategy, braking, above):
    """Above 4480 rpm (no traction there) the generating limit is held at its last node; the BMS takes up to
    200 kW, more than the motors give back there, so the power cap does not bind."""
    top, beyond = (_with(drv_torque=braking, lim_charge_power=20000) for _ in range(2))
    top.inv_speed, beyond.inv_speed = [SPEED_TOP_RAW] * 4, [SPEED_TOP_RAW + above] * 4
    _same_above_the_top(make, strategy, top, beyond)


def _traction_at(speed: int, discharge_raw: int, demand: int) -> Inputs:
    return _with(inv_speed=[speed] * 4, lim_discharge_power=discharge_raw, drv_torque=demand)


@ABOVE
@given(strategy=STRATEGIES, speed=st.integers(c.MIN_POWER_SPEED_RAW, MAX_SPEED_RAW - 1),
       discharge=st.integers(41, 20000), more=st.integers(0, 32000))  # fmt: skip
@example(strategy=c.VDCLINK, speed=4000, discharge=100, more=2000)  # 1000 rpm, the power cap binding
def test_demands_beyond_the_four_motors_limits_give_the_same_setpoints(make, strategy, speed, discharge, more):
    """Once the demand asks more than four motors at their limit (the tables' γ <= 0.5 then gives each motor
    the limit), a larger demand changes nothing, with the BMS's power cap binding or not."""
    from firmware_model import lookup

    motoring, _ = lookup.torque_limits(CALIBRATION, speed, HEALTHY.bms_voltage)
    saturating = -(-4 * motoring * c.Q14_ONE // CALIBRATION.drive_to_shaft_q14)  # shaft = wheel * ratio (Q14)
    demands = [saturating, min(saturating + more, 32000)]
    outs = [_settled(make(strategy), _traction_at(speed, discharge, d)) for d in demands]
    assert outs[0] == outs[1]


@ABOVE
@given(strategy=STRATEGIES, discharge=st.sampled_from([0, 40]) | st.integers(0, 40),
       speed=st.sampled_from([0, c.MIN_POWER_SPEED_RAW - 1, c.MIN_POWER_SPEED_RAW]) | st.integers(0, 100),
       demand=st.integers(1, 32000))  # fmt: skip
@example(strategy=c.VDCLINK, discharge=40, speed=0, demand=32000)
def test_no_traction_from_the_vcu_when_the_bms_gives_no_more_than_the_auxiliary_load(
    make, strategy, discharge, speed, demand
):
    """The allocation's rule (above) through the whole step, Python and C: at most 400 W from the BMS, no
    motoring setpoint, at a standstill and at the speed where the power cap starts too."""
    out = _settled(make(strategy), _traction_at(speed, discharge, demand))
    assert out[:4] == (0, 0, 0, 0)


@ABOVE
@given(strategy=STRATEGIES, discharge=st.integers(41, 60) | st.integers(41, 20000), demand=st.integers(1, 32000),
       speed=st.one_of(st.just(c.MIN_POWER_SPEED_RAW), st.integers(c.MIN_POWER_SPEED_RAW, MAX_SPEED_RAW - 1)),
)  # fmt: skip
@example(strategy=c.VDCLINK, discharge=41, demand=32000, speed=c.MIN_POWER_SPEED_RAW)  # 10 W at 1 rpm
def test_motoring_power_stays_within_the_bms_discharge_limit_less_the_auxiliary_load(
    make, strategy, discharge, demand, speed
):
    """From 1 rpm on (below it P = T w is ~0 and the cap is not computed): the shaft power of the four
    setpoints, sum(T) w, is at most what the BMS gives beyond the 400 W auxiliary load (the motors' losses come
    on top, so the electrical power is more, never less). A few watts left bind the cap even at 1 rpm."""
    out = _settled(make(strategy), _traction_at(speed, discharge, demand))
    shaft_w = sum(out[:4]) * 0.01 * speed * 0.25 * math.pi / 30.0  # 0.01 Nm, 0.25 rpm
    assert shaft_w <= discharge * 10 - CALIBRATION.aux_power_w  # 10 W (BmsLim_DischargePower)


@ABOVE
@given(strategy=STRATEGIES, charge=st.integers(0, 60) | st.integers(0, 20000), braking=st.integers(-32000, -1),
       speed=st.integers(c.MIN_POWER_SPEED_RAW, MAX_SPEED_RAW - 1))  # fmt: skip
@example(strategy=c.VDCLINK, charge=0, braking=-34, speed=17000)  # 400 W at 4250 rpm: a cap of about 1 Nm
def test_braking_never_asks_the_motors_for_more_than_the_demand(make, strategy, charge, braking, speed):
    """The limits and the BMS's charge limit may take torque off a braking demand, never add to it: the four
    setpoints together are within the demand at the shafts (the wheel demand times the gear, Q14)."""
    out = _settled(make(strategy), _with(drv_torque=braking, lim_charge_power=charge, inv_speed=[speed] * 4))
    shaft_demand = braking * CALIBRATION.brake_to_shaft_q14 // c.Q14_ONE  # 0.01 Nm, < 0
    assert all(t <= 0 for t in out[:4]) and sum(out[:4]) >= shaft_demand


@pytest.mark.parametrize(("demand", "brake", "overridden"), [(1, 21, True), (8000, 21, True), (32000, 200, True),
                                                            (8000, 20, False), (1, 20, False)])  # fmt: skip
def test_the_brake_pedal_past_10_percent_overrides_any_positive_demand(make, demand, brake, overridden):
    """Design: the pedal above 10 % (20 raw of 0.5 %) with a positive demand: the demand is ignored, the
    setpoints go to zero and the override flag is set; at 10 % the demand stands."""
    out = _settled(make(c.VDCLINK), _with(drv_torque=demand, drv_brake=brake))
    assert (out[:4] == (0, 0, 0, 0)) == overridden
    assert bool(out[9] & c.FLT_BRAKE_OVERRIDE) == overridden  # fault flags, the 10th output


@ABOVE
@given(strategy=STRATEGIES, demand=st.integers(1, 4000), speed=st.integers(0, 8000))
@example(strategy=c.VDCLINK, demand=1, speed=4000)
def test_below_every_limit_the_four_setpoints_add_up_to_the_demand_at_the_shafts(make, strategy, demand, speed):
    """Up to 1000 Nm at the wheels and 2000 rpm (below the motors' and the BMS's limits): the four setpoints
    add up to the wheel demand times the gear (Q14), less the count the halving per axle may truncate."""
    out = _settled(make(strategy), _with(drv_torque=demand, inv_speed=[speed] * 4, lim_discharge_power=20000))
    shaft = demand * CALIBRATION.drive_to_shaft_q14 // c.Q14_ONE
    assert shaft - 1 <= sum(out[:4]) <= shaft


@pytest.mark.parametrize(("speed", "traction"), [(MAX_SPEED_RAW - 1, True), (MAX_SPEED_RAW, False),
                                                 (MAX_SPEED_RAW + 1, False)])  # fmt: skip
def test_no_traction_from_the_motors_top_speed_on(make, speed, traction):
    """4400 rpm is the motors' top speed: from it on, no motoring torque (braking stays)."""
    out = _settled(make(c.VDCLINK), _with(inv_speed=[speed] * 4, lim_discharge_power=20000))
    assert (sum(out[:4]) > 0) == traction
