"""The firmware built for the vehicles that are not the paper's (`tiny`: a 48 V people mover with dq motors;
`shuttle-pm25`: measured motor maps at one voltage; `orion-bus`: a 12 m bus on its own wire's steps): tiny's
table format from its own figures, the Python model = host C = Cortex-M4 in QEMU frame for frame over the whole
Manhattan cycle, the fixed point beside the float, the fault campaign within the limits; a vehicle no wire can
carry refused; the calibration file checked; the caches."""

from __future__ import annotations

import json
import shutil
from importlib import resources

import numpy as np
import pytest

from dbc.scaling import Scales
from firmware_model import calib
from firmware_model.vcu import Vcu
from hil.bench.clock import START
from hil.cli.main import EXIT_BAD_INPUT, EXIT_OK, main
from hil.ecu.fixed_controller import FixedController, calibration_for
from hil.ecu.host_c import CVcu
from plant import cache, maps, wire_fit
from plant.cycle import load_shipped
from plant.simulate import simulate
from plant.vehicle_file import load
from tests.conftest import RecordingVcu
from tests.once import computed_once
from tests.test_pil import python_answers
from tests.vcu_inputs import PlantFrames, lockstep

TINY = load("tiny").params
VDCLINK = 2
OTHERS = ("tiny", "shuttle-pm25", "orion-bus")  # the shipped vehicles beside the shuttle (whose own tests are the
# others)


@pytest.fixture(scope="module", params=OTHERS)
def vehicle(request):
    return load(request.param).params


@pytest.fixture(scope="module")
def tiny_cal():
    return calibration_for(TINY, "paper", maps.default_map(TINY))


@pytest.fixture(scope="module")
def runs(vehicle, tmp_path_factory):
    """The full Manhattan cycle: the float reference and the Python firmware (its steps recorded), and the
    calibration."""

    def compute():
        lm = maps.default_map(vehicle)
        cal = calibration_for(vehicle, "paper", lm)
        manhattan = load_shipped("manhattan")
        recorder = RecordingVcu(Vcu(cal, VDCLINK))
        fixed = simulate(manhattan, "vdclink", "paper", 0.20, params=vehicle, loss_map=lm,
                         controller=FixedController(recorder, vehicle, Scales(*cal.wire_steps)))  # fmt: skip
        floating = simulate(manhattan, "vdclink", "paper", 0.20, params=vehicle, loss_map=lm)
        return fixed, floating, recorder, cal

    return computed_once(tmp_path_factory, f"runs-{vehicle.name}", compute)


def test_tinys_table_format_is_worked_from_its_own_figures(tiny_cal):
    # by hand from tiny.toml: 4400 rpm / 0.25 rpm = 17,600 raw: 128 rpm cells (2^9), 35 of them under 40;
    # its two motors' peak wheel torque 2096 Nm (`vehicle show tiny`) / 0.25 Nm = 8,384 raw: 64 Nm cells (2^8),
    # 33 of them under 48; its V_dc axis 36-60 V (37.5-60 V rounded to 2 V steps): 2,400 raw from 3,600, cells
    # of 2.56 V (2^8), 10 of them under 12; the fallback is its 37.5 V floor, the band 48 V / 30 = 1.6 V
    assert tuple(tiny_cal.fmt) == (9, 35, 8, 33, 3600, 8, 10)
    assert (tiny_cal.vdc_fallback_raw, tiny_cal.vdc_plausibility_raw) == (3750, 160)
    assert len(tiny_cal.gamma_vdclink) == 35 * 10 * 33


def test_the_shuttles_fallback_and_plausibility_band_are_the_70_v_floor_and_3_v_it_always_had():
    from firmware_model.calibration import CALIBRATION

    assert (CALIBRATION.vdc_fallback_raw, CALIBRATION.vdc_plausibility_raw) == (7000, 300)  # 0.01 V


def test_the_fixed_point_energy_is_within_a_tenth_of_a_percent_of_the_float(runs):
    fixed, floating, _, _ = runs
    assert fixed.distance_km > 3.3 and floating.max_speed_error_kmh < 2.0
    assert abs(fixed.energy_kj / floating.energy_kj - 1.0) < 1e-3


def _frames(recorder, cal) -> tuple[list, list]:
    plant = PlantFrames()
    steps = [[plant.tick.frame([START])], *(plant.step(k, inp) for k, (inp, _) in enumerate(recorder.steps))]
    return steps, python_answers([out for _, out in recorder.steps], cal.motors_per_axle)


def test_the_host_c_sends_the_python_models_frames_over_the_whole_manhattan_cycle(runs, c_library):
    steps, expected = _frames(runs[2], runs[3])
    assert len(steps) > 108_000
    assert lockstep(CVcu(c_library(runs[3]), VDCLINK).node_logic(), steps) == expected


@pytest.mark.skipif(
    shutil.which("qemu-system-arm") is None or shutil.which("arm-none-eabi-gcc") is None,
    reason="needs qemu-system-arm and gcc-arm-none-eabi (apt install qemu-system-arm gcc-arm-none-eabi "
    "libnewlib-arm-none-eabi; .ci/run installs them)",
)
def test_the_firmware_in_qemu_sends_the_python_models_frames_over_the_whole_manhattan_cycle(runs):
    from hil.ecu.pil import PilVcu
    from hil.ecu.target_build import build_firmware

    steps, expected = _frames(runs[2], runs[3])
    pil = PilVcu(build_firmware(runs[3]), VDCLINK).node_logic()
    try:
        got = lockstep(pil, steps)
    finally:
        pil.close()
    assert [k for k, (a, b) in enumerate(zip(got, expected, strict=True)) if a != b] == []


def test_the_fault_campaign_keeps_every_torque_command_within_its_limits(capsys, vehicle):
    argv = ["faults", "--vehicle", vehicle.name, "--duration", "60", "--seeds", "1", "--workers", "2", "--json"]
    code = main(argv)
    report = json.loads(capsys.readouterr().out)
    assert code == EXIT_OK and report["vehicle"]["name"] == vehicle.name
    assert report["baseline"]["limit_violations"] == 0 and len(report["results"]) >= 10
    assert all(r["limit_violations"] == 0 for r in report["results"])
    # every fault the matrix states a detection time for is detected within it on this vehicle too: a fault
    # sized for the shuttle (10 V off, inside the bus's 10.7 V band) would go unseen
    timed = [r for r in report["results"] if r["ftti_ms"] is not None]
    assert timed and [(r["fault"], r["detection_ms"]) for r in timed if not r["within_ftti"]] == []


def test_a_vehicle_no_wire_can_carry_is_refused_naming_the_signal(capsys, tmp_path, monkeypatch):
    big = tmp_path / "big.toml"
    toml = (resources.files("plant.data") / "vehicles" / "tiny.toml").read_text()
    big.write_text(toml.replace("current_limit_a = 400.0", "current_limit_a = 800.0"))  # 2 x the torque
    monkeypatch.setattr(wire_fit, "MULTIPLIER_MAX", 1)  # a wire that cannot coarsen its steps
    out_dir = tmp_path / "ecu"
    code = main(["tables", "--vehicle", str(big), "--out", str(out_dir)])
    err = capsys.readouterr().err
    assert code == EXIT_BAD_INPUT and len(err.strip().splitlines()) == 1, err
    assert "does not fit the wire: TrqCmd_Setpoint (VCU_TRQ_CMD_FL) carries -200..200 Nm at its coarsest" in err
    assert not out_dir.exists()


@pytest.mark.parametrize("verb", [["vehicle", "check"], ["tables", "--out", "OUT", "--vehicle"]])
def test_a_vehicle_whose_calibration_would_overflow_the_firmwares_int32_is_refused_in_one_line(
    capsys, tmp_path, verb
):
    """The shuttle on a 5:1 gear: a wheel demand raw turns into a shaft torque raw by 25/(5 x 0.95) x 2^14 =
    86,231 (Q14), and Drv_TorqueDemand's 32000 counts times that pass 2^31 (vcu.c's first #error). Refused by
    `vehicle check` and `tables` before anything is written, not at the C's build."""
    low = tmp_path / "gear5.toml"
    toml = (resources.files("plant.data") / "vehicles" / "shuttle.toml").read_text()
    low.write_text(toml.replace("gear_ratio = 11.258947368421053", "gear_ratio = 5.0").replace(
        'name = "shuttle"', 'name = "gear5"'))  # fmt: skip
    out_dir = tmp_path / "ecu"
    argv = [str(out_dir) if a == "OUT" else a for a in verb]
    assert main([*argv, str(low)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert "Drv_TorqueDemand's maximum x drive_to_shaft_q14 (traction) overflows int32" in err
    assert not out_dir.exists()


def test_a_motor_faster_than_the_speed_signal_is_refused_whatever_the_steps():
    import dataclasses

    fast = dataclasses.replace(TINY, motor=dataclasses.replace(TINY.motor, max_speed_rpm=8050.0))
    with pytest.raises(wire_fit.WireFitError, match=r"Inv_MotorSpeed \(INV_FL_STATUS\) carries -8000..8000 rpm, "):
        wire_fit.scales(fast, maps.default_map(TINY))


def test_tables_out_writes_the_vehicles_dbc_which_cantools_reads_with_its_steps(tmp_path):
    out_dir = tmp_path / "ecu"
    big = tmp_path / "big.toml"
    toml = (resources.files("plant.data") / "vehicles" / "tiny.toml").read_text()
    big.write_text(toml.replace("current_limit_a = 400.0", "current_limit_a = 800.0"))  # about 2 x the torque
    assert main(["tables", "--vehicle", str(big), "--out", str(out_dir), "--quiet"]) == EXIT_OK
    import cantools

    db = cantools.database.load_file(out_dir / "tiny.dbc", strict=True)
    setpoint = db.get_message_by_name("VCU_TRQ_CMD_FL").get_signal_by_name("TrqCmd_Setpoint")
    cal = calib.load(out_dir / "calibration.json")
    peak_nm = max(cal.motoring_limit) * setpoint.scale
    assert setpoint.maximum < 2 * 2 * 110.0 and peak_nm <= setpoint.maximum  # the smallest step that carries it
    assert setpoint.scale == pytest.approx(0.01 * cal.wire_steps[0]) and cal.wire_steps[0] > 1


@pytest.mark.parametrize(
    ("edit", "needle"),
    [
        (lambda d: d.pop("gamma_vnorm"), "gamma_vnorm: missing"),
        (lambda d: d.update(gamma_vnorm="zz"), "gamma_vnorm: must be hex bytes"),
        (lambda d: d.update(gamma_vnorm="65"), "gamma_vnorm: must be hex bytes of gamma raw 0..100"),
        (lambda d: d.update(motoring_limit=[1, 2, 3]), "motoring_limit: must have 360 entries"),
        (lambda d: d.update(generating_limit=[-1] * 360), "generating_limit: must be a non-empty array of whole"),
        (lambda d: d.update(aux_power_w=1.5), "aux_power_w: must be a whole number within int32"),
        (lambda d: d.update(ir_drop_q16=1 << 40), "ir_drop_q16: must be a whole number within int32"),
        (lambda d: d["fmt"].update(speed_cells=-1), "fmt.speed_cells: must be a whole number"),
        (lambda d: d.update(version=2), "format: must be 'shuttle-hil calibration' version 1"),
        (lambda d: d.update(ocv_soc_raw=[0, 0] + [1] * 10), "ocv_soc_raw: must increase strictly"),
        (lambda d: d.update(rate_per_tick=-5), "rate_per_tick: must be a whole number of counts >= 1"),
        (lambda d: d.update(safe_ramp_per_tick=0), "safe_ramp_per_tick: must be a whole number of counts >= 1"),
        (lambda d: d.update(aux_current_raw=-1), "aux_current_raw: must be a whole number of counts >= 0"),
        (lambda d: d.update(rate_per_tick=2**31 - 1), "headroom: a torque limit + the rate limit (ramp) overflows"),
        (lambda d: d.update(drive_to_shaft_q14=70_000), "headroom: Drv_TorqueDemand's maximum x drive_to_shaft_q14"),
    ],
)
def test_a_bad_calibration_file_is_one_line_naming_the_field(tmp_path, edit, needle):
    from firmware_model.calibration import CALIBRATION

    doc = json.loads(calib.to_json(CALIBRATION))
    edit(doc)
    path = tmp_path / "calibration.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(calib.CalibrationError) as info:
        calib.load(path)
    assert str(path) in str(info.value) and needle in str(info.value) and "\n" not in str(info.value)


def test_a_second_build_of_a_vehicles_map_loads_it_from_the_disk_cache_and_a_damaged_entry_is_rebuilt(
    tmp_path, monkeypatch
):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    maps.default_map.cache_clear()
    try:
        built = maps.default_map(TINY)
        [entry] = (tmp_path / "shuttle-hil").glob("maps-*/*.npz")
        maps.default_map.cache_clear()
        real_build = maps.build
        monkeypatch.setattr(maps, "build", lambda *a: pytest.fail("built again: the cache was not read"))
        loaded = maps.default_map(TINY)
        monkeypatch.setattr(maps, "build", real_build)
        assert np.array_equal(loaded.p_cu_w, built.p_cu_w) and np.array_equal(loaded.v_dc, built.v_dc)
        entry.write_bytes(b"not a map")
        maps.default_map.cache_clear()
        again = maps.default_map(TINY)
        assert np.array_equal(again.p_fe_w, built.p_fe_w) and entry.stat().st_size > 1000
    finally:
        maps.default_map.cache_clear()
    assert cache.root() == tmp_path / "shuttle-hil"
