"""The VCU's mode machine, ramps and derating against the design, written out as tables of cases.

The expected sequences are not computed by a second model: they are the design's rules (firmware_model/vcu.py's
docstring, the README's VCU section) spelled out by hand with the design's figures as literals: a worse mode at
once, a better one after 20 steps in a row that ask for it (200 ms); setpoints move 25 Nm a step (2500 raw) in
NORMAL and DEGRADED, 5 Nm (500 raw) in SAFE; DEGRADED and SAFE halve the torque limits.
"""

from __future__ import annotations

import copy

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_model import config as c
from firmware_model.calibration import CALIBRATION
from firmware_model.io import Inputs
from firmware_model.vcu import Vcu
from tests.vcu_inputs import HEALTHY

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
}


def _expand(runs: list[tuple[str, int]]) -> list[str]:
    return [item for item, count in runs for _ in range(count)]


@pytest.fixture(params=["python", "c"])
def make(request):
    """The VCU under test: the Python model, or the C through ctypes (each held to the table on its own)."""
    if request.param == "python":
        return lambda strategy: Vcu(CALIBRATION, strategy)
    from hil.ecu.host_c import CVcu

    lib = request.getfixturevalue("vcu_c")
    return lambda strategy: CVcu(lib, strategy)


def _normal(make, strategy: int = c.VDCLINK):
    vcu = make(strategy)
    for _ in range(RECOVERY + 5):
        out = vcu.step(HEALTHY)
    assert out.vcu_mode == c.NORMAL
    return vcu


MODE_CASES = {
    # name: (start in NORMAL?, inputs, expected mode after each step)
    "start-up": (False, [("H", 20)], [(S, 19), (N, 1)]),
    "degraded then 20 healthy": (True, [("F1", 1), ("H", 20)], [(D, 20), (N, 1)]),
    "recovery interrupted half-way restarts": (True, [("F1", 1), ("H", 10), ("I", 1), ("H", 20)], [(D, 31), (N, 1)]),
    "recovery interrupted at step 19 restarts": (True, [("F1", 1), ("H", 19), ("F1", 1), ("H", 20)], [(D, 40), (N, 1)]),
    "safe then 20 healthy": (True, [("F2", 1), ("H", 20)], [(S, 20), (N, 1)]),
    "safe interrupted restarts": (True, [("F2", 1), ("H", 12), ("F2", 1), ("H", 20)], [(S, 33), (N, 1)]),
    "safe to degraded after 20 asking for it": (True, [("F2", 1), ("F1", 21)], [(S, 20), (D, 2)]),
    "worse at once from degraded": (True, [("F1", 1), ("F2", 1)], [(D, 1), (S, 1)]),
    "normal to safe at once": (True, [("F2", 1)], [(S, 1)]),
    "a degraded step in normal degrades at once": (True, [("H", 3), ("I", 1), ("H", 1)], [(N, 3), (D, 2)]),
    # the plausibility band is 200 rpm (800 raw) either side of the median, inclusive
    "a wheel 200 rpm slow is plausible": (True, [("slow 200", 3)], [(N, 3)]),
    "a wheel 200.25 rpm slow is not": (True, [("slow 200.25", 1)], [(D, 1)]),
    "a wheel 200 rpm fast is plausible": (True, [("fast 200", 3)], [(N, 3)]),
    "a wheel 200.25 rpm fast is not": (True, [("fast 200.25", 1)], [(D, 1)]),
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
def test_an_unknown_strategy_is_refused(strategy):
    with pytest.raises(ValueError, match="unknown strategy"):
        Vcu(CALIBRATION, strategy)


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
