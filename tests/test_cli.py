"""The command line: a clear one-line error and exit 2 on bad input, figures on good input."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from hil.cli.main import main


def _run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        ("t,v\n0,0\n1,1\n", "header"),
        ("time_s,speed_kmh\n0,0\n1,-3\n", "negative"),
        ("time_s,speed_kmh\n0,0\n1,nan\n", "finite"),
        ("time_s,speed_kmh\n0,0\n1,abc\n", "not a number"),
        ("time_s,speed_kmh\n0,0\n0,1\n", "increase"),
        ("", "header"),
    ],
)
def test_bad_cycle_file_gives_one_line_error_and_exit_2(capsys, tmp_path, content, needle):
    path = tmp_path / "cycle.csv"
    path.write_text(content)
    code, _out, err = _run(capsys, "sim", "--cycle-file", str(path))
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and needle in err
    assert "Traceback" not in err


@pytest.mark.parametrize(
    "argv",
    [
        ["sim", "--cycle-file", "/nonexistent/cycle.csv"],
        ["sim", "--soc0", "1.5"],
        ["sim", "--soc0", "-0.1"],
        ["sim", "--soc0", "nan"],
        ["sim", "--strategy", "best"],
        ["sim", "--no-such-flag"],
        ["sim", "--duration", "-5"],
        ["sim", "--aux-w", "-1"],
        ["sim", "--cycle", "nyc"],
        ["sim", "--controller", "analog"],
        ["tables"],
        ["tables", "--out", "/proc/no/such/dir"],
        ["ecu-check", "--out", "/proc/no/such/dir"],
        ["compare", "--log", "bus.xyz", "--duration", "1"],
        ["compare", "--log", "/proc/no/such/dir/bus.log", "--duration", "1", "--strategy", "uniform"],
        ["compare", "--controller", "float"],
        ["plant", "--clock", "bogus"],
        ["replay", "/nonexistent/bus.log"],
        ["ecu", "--strategy", "best"],
        ["frobnicate"],
    ],
)
def test_bad_arguments_give_one_line_error_and_exit_2(capsys, argv):
    code, _out, err = _run(capsys, *argv)
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_sim_json_has_the_documented_schema(capsys):
    code, out, _err = _run(capsys, "sim", "--duration", "40", "--json")
    assert code == 0
    doc = json.loads(out)
    assert set(doc) >= {"cycle", "distance_km", "idle_loss", "controller", "aux_w", "strategies"}
    assert doc["controller"] == "float"
    keys = {
        "energy_kj",
        "km_per_kwh",
        "benefit_pct",
        "soc_end",
        "vdc_start_v",
        "vdc_min_v",
        "wheel_traction_kj",
        "wheel_braking_kj",
        "friction_brake_kj",
        "max_speed_error_kmh",
    }
    assert set(doc["strategies"]) == {"uniform", "vnorm", "vdclink"}
    for s in doc["strategies"].values():
        assert keys <= set(s)
    assert doc["strategies"]["uniform"]["benefit_pct"] == 0.0


def test_aux_load_zero_raises_km_per_kwh(capsys):
    with_aux = json.loads(_run(capsys, "sim", "--duration", "60", "--strategy", "uniform", "--json")[1])
    without = json.loads(_run(capsys, "sim", "--duration", "60", "--strategy", "uniform", "--aux-w", "0", "--json")[1])
    assert without["aux_w"] == 0.0
    assert without["strategies"]["uniform"]["km_per_kwh"] > with_aux["strategies"]["uniform"]["km_per_kwh"]


def test_sim_table_shows_the_papers_figures_beside_the_model(capsys):
    code, out, _ = _run(capsys, "sim", "--quiet")  # the whole cycle: Table 6's
    assert code == 0 and "2609.6" in out and "+6.0 %" in out and "is not shown" not in out


def test_sizing_prints_both_tables(capsys):
    code, out, _ = _run(capsys, "sizing")
    assert code == 0 and "Table 3" in out and "Table 4" in out and "1337.0" in out


def test_maps_writes_npz_and_figures(capsys, tmp_path):
    code, _, _ = _run(capsys, "maps", "--out", str(tmp_path), "--quiet")
    assert code == 0
    for name in ("maps.npz", "fig5_efficiency.png", "fig11_gamma_opt.png"):
        assert (tmp_path / name).stat().st_size > 1000


SCRIPT = shutil.which("shuttle-hil", path=str(Path(sys.executable).parent))


@pytest.mark.skipif(SCRIPT is None, reason="the shuttle-hil console script is not installed beside this Python")
def test_installed_console_script_runs_with_its_package_data(tmp_path):
    """From outside the checkout, so that a non-editable install is really what runs."""
    ecu = tmp_path / "ecu"
    for argv in (
        ["dbc-report"],
        ["codegen", "--out", str(tmp_path), "--quiet"],
        ["sizing"],
        ["tables", "--out", str(ecu), "--quiet"],
    ):
        proc = subprocess.run([SCRIPT, *argv], capture_output=True, text=True, timeout=120, cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "e2e_p01.c").exists()
    assert (ecu / "vcu.c").exists() and (ecu / "gamma_tables.c").exists()
    proc = subprocess.run(
        [SCRIPT, "sim", "--duration", "5", "--strategy", "uniform", "--json"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["cycle"] == "manhattan"


def test_dbc_report_lists_every_message_and_the_bus_load(capsys):
    code, out, _ = _run(capsys, "dbc-report")
    assert code == 0
    for name in ("VCU_TRQ_CMD_FL", "DRIVER_DEMAND", "BMS_STATUS", "BMS_LIMITS", "INV_RR_STATUS", "VCU_STATUS"):
        assert name in out
    assert "500 kbit/s" in out and "%" in out


def test_dbc_report_json_gives_the_load(capsys):
    code, out, _ = _run(capsys, "dbc-report", "--json")
    doc = json.loads(out)
    # cyclic messages only: the lockstep clock is not vehicle traffic
    assert code == 0 and doc["bitrate"] == 500000 and len(doc["messages"]) == 12
    assert doc["load_pct"] == pytest.approx(sum(m["load_pct"] for m in doc["messages"]))


def test_codegen_writes_c_that_compiles_strictly(capsys, tmp_path):
    from dbc.cbuild import WIRE_SOURCES, compile_shared

    code, _, _ = _run(capsys, "codegen", "--out", str(tmp_path), "--quiet")
    assert code == 0
    compile_shared([tmp_path / s for s in WIRE_SOURCES], tmp_path / "lib.so")


def test_codegen_into_an_unwritable_place_is_a_one_line_error(capsys, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    code, _, err = _run(capsys, "codegen", "--out", str(blocker / "sub"))
    assert code == 2 and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("controller", ["fixed", "c"])
def test_sim_with_the_firmware_controller_reports_it_and_stays_near_the_float(capsys, controller):
    runs = {}
    for name in ("float", controller):
        code, out, _err = _run(
            capsys, "sim", "--duration", "120", "--strategy", "vdclink", "--controller", name, "--json"
        )
        assert code == 0
        runs[name] = json.loads(out)
    assert runs[controller]["controller"] == controller
    e_float = runs["float"]["strategies"]["vdclink"]["energy_kj"]
    assert abs(runs[controller]["strategies"]["vdclink"]["energy_kj"] / e_float - 1) < 2e-3


def test_tables_writes_the_calibration_as_data_and_an_ecu_source_set_that_compiles_alone(capsys, tmp_path):
    from dbc.cbuild import compile_shared
    from firmware_model import calib
    from firmware_model.calibration import CALIBRATION

    out_dir = tmp_path / "ecu"
    code, out, _err = _run(capsys, "tables", "--out", str(out_dir), "--json")
    assert code == 0
    doc = json.loads(out)
    assert doc["flash_bytes"]["total"] == sum(v for k, v in doc["flash_bytes"].items() if k != "total")
    for name in ("gamma_tables.h", "gamma_tables.c", "vcu.c", "vcu.h", "vcu_config.h", "ecu.c", "calibration.json"):
        assert (out_dir / name).stat().st_size > 0
    assert doc["source_hash"] in (out_dir / "gamma_tables.h").read_text()
    assert calib.load(out_dir / "calibration.json") == CALIBRATION  # the shuttle's: the committed one
    # every .c of the directory, nothing from elsewhere: the set is whole
    compile_shared(sorted(out_dir.glob("*.c")), tmp_path / "libvcu.so")


@pytest.mark.skipif(
    shutil.which("arm-none-eabi-gcc") is None or shutil.which("cppcheck") is None,
    reason="arm-none-eabi-gcc or cppcheck not installed (apt install gcc-arm-none-eabi cppcheck)",
)
@pytest.mark.parametrize("vehicle", ["shuttle", "tiny"])  # two motors per axle, and one (its factors of 1: 2.2)
def test_ecu_check_prints_cortex_m4_sizes_and_misra_findings(capsys, tmp_path, vehicle):
    from hil.ecu.target_check import CHECKED

    code, out, _err = _run(capsys, "ecu-check", "--vehicle", vehicle, "--out", str(tmp_path), "--no-pil", "--json")
    assert code == 0
    doc = json.loads(out)
    assert {s["name"] for s in doc["cortex_m4"]} == set(CHECKED)
    # the application C is clean; the PIL target's scheduler and port keep the deviations of register access
    # through a cast address (11.4) and the port's byte view of the caller's buffer (11.5)
    assert set(doc["misra"]) == {"misra-c2012-11.4", "misra-c2012-11.5"}
    where = {w.split(":")[0] for ws in doc["misra"].values() for w in ws}
    assert where == {"main.c", "can_port_semihost.c"}


def _subcommands() -> list[str]:
    from hil.cli.main import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    return sorted(sub.choices)


@pytest.mark.parametrize("command", _subcommands())
def test_every_command_has_help_with_an_example(capsys, command):
    with pytest.raises(SystemExit) as done:
        main([command, "--help"])
    assert done.value.code == 0
    text = capsys.readouterr().out
    assert f"example: shuttle-hil {command}" in text


@pytest.mark.parametrize("command", ["sim", "compare", "plant", "replay", "sizing", "dbc-report", "tables",
                                     "ecu-check", "faults", "fit-motor"])  # fmt: skip
def test_every_command_that_prints_figures_offers_json(command):
    from hil.cli.main import build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "command")
    assert "--json" in sub.choices[command]._option_string_actions
