"""Motors and axles as data (`[driveline] motors_per_axle`, `driven_axles`): one motor per axle is, to the
physics, two motors' windings in parallel; the firmware ignores the inverters the vehicle does not have and
commands them OFF at 0 Nm; a vehicle with one driven axle is accepted as a file and refused by the split
strategies."""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from dbc.scaling import Scales, database
from firmware_model import lookup
from firmware_model.calib import Calibration
from firmware_model.calibration import CALIBRATION
from firmware_model.config import (
    CMD_OFF,
    CMD_TORQUE,
    DEGRADED,
    FLT_INVERTER,
    FLT_RANGE,
    FLT_SPEED_PLAUSIBILITY,
    NORMAL,
    RECOVERY_TICKS,
    SAFE,
)
from firmware_model.io import Inputs
from firmware_model.vcu import Vcu
from hil.bench.vcu_node import VcuLogic
from hil.cli.main import EXIT_BAD_INPUT, EXIT_OK, main
from hil.ecu.fixed_controller import calibration_for
from hil.ecu.host_c import CVcu
from plant import maps, motor
from plant.cycle import load_shipped
from plant.simulate import simulate
from plant.vehicle_file import load
from tests.vcu_inputs import HEALTHY, PlantFrames, lockstep

TINY = load("tiny").params  # one 110 Nm motor per axle
VDCLINK = 2
FL, FR, RL, RR = range(4)


def _two_per_axle(p):
    """tiny with two motors per axle, each of them half its motor: the same flux linkage, twice the inductances
    and resistances, half the current (the windings of its motor split in two)."""
    m = p.motor
    half = dataclasses.replace(m, ld_h=2 * m.ld_h, lq_h=2 * m.lq_h, ra_ohm=2 * m.ra_ohm, rc_ohm=2 * m.rc_ohm,
                               current_limit_a=m.current_limit_a / 2)  # fmt: skip
    return dataclasses.replace(p, driveline=dataclasses.replace(p.driveline, motors_per_axle=2), motor=half)


def test_a_motor_of_two_windings_in_parallel_gives_twice_the_torque_and_loss_at_the_same_voltages():
    """The dq equations' scaling law (Eq. 10-15): halving L and R at the same psi_a and doubling the current
    doubles torque, copper and iron loss and keeps every voltage; the oracle is the law, not the model."""
    half = _two_per_axle(TINY).motor
    speed, torque, v_dc = np.array([500.0, 2000.0, 3500.0]), np.array([30.0, 20.0, 8.0]), np.array([40.0, 48.0, 56.0])
    one, each = motor.solve(TINY.motor, speed, 2 * torque, v_dc), motor.solve(half, speed, torque, v_dc)
    assert one.feasible.all() and each.feasible.all()
    for name in ("i_d_a", "i_q_a", "p_mech_w", "p_cu_w", "p_fe_w", "p_elec_w"):
        assert getattr(one, name) == pytest.approx(2 * getattr(each, name), rel=1e-9), name
    for name in ("v_d_v", "v_q_v"):
        assert getattr(one, name) == pytest.approx(getattr(each, name), rel=1e-9), name
    assert motor.torque_limit_nm(TINY.motor, speed, v_dc) == pytest.approx(
        2 * motor.torque_limit_nm(half, speed, v_dc), rel=1e-9
    )


@pytest.mark.parametrize("strategy", ["uniform", "vdclink"])
def test_one_motor_per_axle_uses_the_energy_of_two_half_motors_per_axle_over_manhattan(strategy):
    """Over the whole cycle the vehicle with one motor per axle and the one with two half motors per axle draw
    the same energy from the pack: a plant that counts a motor's power once per wheel instead of once per
    motor, or splits an axle's torque over motors it does not have, breaks the equality."""
    manhattan = load_shipped("manhattan")
    one = simulate(manhattan, strategy, params=TINY, keep_trace=False)
    two = simulate(manhattan, strategy, params=_two_per_axle(TINY), keep_trace=False)
    assert one.energy.battery_terminal == pytest.approx(two.energy.battery_terminal, rel=1e-9)
    assert one.energy.copper_loss == pytest.approx(two.energy.copper_loss, rel=1e-9)
    assert one.max_speed_error_kmh < 1.0  # and it follows the cycle


# -- the firmware with one motor per axle --------------------------------------------------------------


@pytest.fixture(scope="module")
def tiny_cal() -> Calibration:
    return calibration_for(TINY, "paper", maps.default_map(TINY))


def _healthy(cal: Calibration, wheel_torque_nm: float) -> Inputs:
    """Every message fresh and plausible for this calibration's wire, the driver in DRIVE at 1000 rpm."""
    steps = Scales(*cal.wire_steps)
    inp = copy.deepcopy(HEALTHY)
    inp.drv_torque = round(wheel_torque_nm / (0.25 * steps.demand))
    inp.bms_current = 0
    inp.bms_voltage = lookup.expected_vdc_raw(cal, 0, inp.bms_soc)
    return inp


def _hostile(inp: Inputs) -> Inputs:
    """FR reports an Inv_State beyond its range (3 bits, 0..3), RR a fault and a wheel at standstill."""
    inp = copy.deepcopy(inp)
    inp.inv_state[FR] = 7
    inp.inv_state[RR], inp.inv_speed[RR] = 3, 0
    return inp


def _run(logic, cal: Calibration, inputs: Inputs, n: int) -> dict[str, dict]:
    """n lockstep steps through the wire; the last step's frames decoded by cantools on the vehicle's DBC, by
    message name."""
    plant = PlantFrames()
    answers = lockstep(logic, [plant.step(k, inputs) for k in range(n)])
    db = database(Scales(*cal.wire_steps))
    return {db.get_message_by_frame_id(fid).name: db.decode_message(fid, data, decode_choices=False)
            for fid, data in answers[-1]}


def test_with_one_motor_per_axle_the_absent_inverters_frames_are_ignored_and_their_commands_are_off_at_0_nm(
    tiny_cal, c_library
):
    """tiny (FL and RL only): a hostile FR and RR (a value out of range, a fault, an implausible speed) raise no
    flag and leave it NORMAL, FR and RR are commanded OFF at 0 Nm and the demand goes to FL and RL; the host C
    answers the same frames. The same frames on the shuttle (two per axle) are two bad inverters."""
    steps = RECOVERY_TICKS + 10
    inputs = _hostile(_healthy(tiny_cal, 1000.0))
    python = _run(VcuLogic(Vcu(tiny_cal, VDCLINK)), tiny_cal, inputs, steps)
    c = _run(CVcu(c_library(tiny_cal), VDCLINK).node_logic(), tiny_cal, inputs, steps)
    assert c == python
    fl, fr, rl, rr = (python[f"VCU_TRQ_CMD_{w}"] for w in ("FL", "FR", "RL", "RR"))
    status = python["VCU_STATUS"]
    assert status["Vcu_Mode"] == NORMAL and not any(v for k, v in status.items() if k.startswith("Vcu_Flt"))
    for absent in (fr, rr):
        assert (absent["TrqCmd_Enable"], absent["TrqCmd_Mode"], absent["TrqCmd_Setpoint"]) == (0, CMD_OFF, 0)
    for present in (fl, rl):
        assert present["TrqCmd_Mode"] == CMD_TORQUE and present["TrqCmd_Enable"] == 1
    # the ramp has reached the demand: its motors' shaft torques carry the 1000 Nm at the wheels
    shaft_nm = (fl["TrqCmd_Setpoint"] + rl["TrqCmd_Setpoint"]) * TINY.driveline.gear_ratio
    assert shaft_nm * TINY.driveline.gear_efficiency == pytest.approx(1000.0, rel=0.01)

    shuttle = Vcu(CALIBRATION, VDCLINK)
    for _ in range(steps):
        out = shuttle.step(_hostile(HEALTHY))
    assert out.fault_flags & FLT_RANGE and out.fault_flags & FLT_INVERTER and out.vcu_mode != NORMAL


def test_with_one_motor_per_axle_a_bad_front_inverter_is_degraded_and_both_bad_are_safe(tiny_cal):
    """From NORMAL, FL at fault: one bad inverter of the two, DEGRADED (uniform split, derated); FL and RL: SAFE."""
    inp = _healthy(tiny_cal, 1000.0)
    for bad, mode in (((FL,), DEGRADED), ((FL, RL), SAFE)):
        vcu = Vcu(tiny_cal, VDCLINK)
        for _ in range(RECOVERY_TICKS + 5):
            out = vcu.step(inp)
        assert out.vcu_mode == NORMAL
        faulty = copy.deepcopy(inp)
        for w in bad:
            faulty.inv_state[w] = 3
        for _ in range(5):
            out = vcu.step(faulty)
        assert out.vcu_mode == mode and out.fault_flags & FLT_INVERTER


# -- one driven axle --------------------------------------------------------------------------------------


@pytest.fixture
def rear_only(tmp_path):
    text = (Path(__file__).parents[1] / "plant/data/vehicles/tiny.toml").read_text()
    text = text.replace('driven_axles = "both"', 'driven_axles = "rear"')
    path = tmp_path / "rear.toml"
    path.write_text(text.replace('name = "tiny"', 'name = "tiny-rear"'))
    return path


def test_a_vehicle_with_one_driven_axle_is_accepted_as_a_file_and_shown_without_a_split(capsys, rear_only):
    assert main(["vehicle", "check", str(rear_only)]) == EXIT_OK
    assert main(["vehicle", "show", str(rear_only)]) == EXIT_OK
    out = capsys.readouterr().out
    assert "peak wheel torque, 1 motor " in out and "no front/rear split" in out


@pytest.mark.parametrize(
    "verb", [["sim"], ["compare"], ["tables", "--out", "OUT"], ["maps", "--out", "OUT"], ["plant"], ["sweep"]]
)
def test_the_split_strategies_refuse_a_vehicle_with_one_driven_axle_in_one_line(capsys, tmp_path, rear_only, verb):
    out_dir = tmp_path / "out"
    argv = [str(out_dir) if a == "OUT" else a for a in verb]
    assert main([*argv, "--vehicle", str(rear_only)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "drives its rear axle only" in err and "Traceback" not in err
    assert not out_dir.exists()


def test_the_ecu_c_has_a_motor_in_each_wheel_of_its_calibration_and_none_beyond_the_four(tiny_cal, c_library, vcu_c):
    """vcu_has_motor (what ecu.c asks before it sends a command): the shuttle's four wheels, tiny's FL and RL;
    no wheel below 0 or past RR."""
    import ctypes

    for lib, expected in ((vcu_c, (1, 1, 1, 1)), (c_library(tiny_cal), (1, 0, 1, 0))):
        has_motor = ctypes.CDLL(str(lib)).vcu_has_motor
        has_motor.argtypes, has_motor.restype = [ctypes.c_int32], ctypes.c_bool
        assert tuple(int(has_motor(w)) for w in range(4)) == expected
        assert not has_motor(-1) and not has_motor(4) and not has_motor(-(2**31))


@pytest.mark.parametrize("c", [False, True], ids=["python", "c"])
def test_with_one_motor_per_axle_the_faster_wheel_is_the_speed_and_the_slower_is_checked_against_it(
    tiny_cal, c_library, c
):
    """Two speeds have no median: the faster is the speed (the lower limits and power cap), so FL reading 0 while
    RL turns past the motor's top is implausible (DEGRADED) and gets no traction (overspeed), where their mean
    would have had half the top's; 190 rpm apart is within the 200 rpm band, 210 rpm is not (the whole
    difference counts, not half of it)."""
    make = (lambda: CVcu(c_library(tiny_cal), VDCLINK)) if c else (lambda: Vcu(tiny_cal, VDCLINK))
    base = _healthy(tiny_cal, 1000.0)

    def settled(fl_rpm: float, rl_rpm: float):
        vcu, inp = make(), copy.deepcopy(base)
        inp.inv_speed[FL], inp.inv_speed[RL] = round(4 * fl_rpm), round(4 * rl_rpm)  # 0.25 rpm
        for _ in range(RECOVERY_TICKS + 5):
            out = vcu.step(inp)
        return out

    assert settled(1000, 1190).vcu_mode == NORMAL
    out = settled(1000, 1210)
    assert out.vcu_mode == DEGRADED and out.fault_flags & FLT_SPEED_PLAUSIBILITY
    top_rpm = TINY.motor.max_speed_rpm
    out = settled(0, top_rpm + 100)
    assert out.vcu_mode == DEGRADED and out.fault_flags & FLT_SPEED_PLAUSIBILITY
    assert out.setpoint == [0, 0, 0, 0]
    assert settled(top_rpm / 2, top_rpm / 2).setpoint[FL] > 0  # the demand would move it at the mean's speed
