"""A vehicle is a file: the shipped shuttle is the paper's, `--vehicle` reaches the runs, and every bad file is
refused with one line naming the file, the key and the rule (exit 2)."""

from __future__ import annotations

import csv
import json
import re
from importlib import resources

import pytest

from hil.cli.main import EXIT_BAD_INPUT, EXIT_OK, main
from plant import vehicle_file
from plant.params import DEFAULT

SHUTTLE = (resources.files("plant.data") / "vehicles" / "shuttle.toml").read_text(encoding="utf-8")


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _edited(old: str, new: str) -> str:
    """The shuttle's file with one line (matched from its start) replaced; the test fails if it is not there."""
    pattern = re.compile(rf"^{re.escape(old)}.*$", re.MULTILINE)
    assert pattern.search(SHUTTLE), old
    return pattern.sub(lambda _m: new, SHUTTLE, count=1)


def test_the_shipped_shuttle_holds_the_papers_table_1_and_section_5_figures():
    v, b, d = DEFAULT.vehicle, DEFAULT.battery, DEFAULT.driveline
    assert (v.mass_kg, v.curb_mass_kg, v.frontal_area_m2, v.drag_coefficient) == (3500, 2400, 4.73, 0.4)  # Table 1
    assert b.energy_kwh == 15 and (b.ocv_v[0], b.ocv_v[-1]) == (73, 108)  # Table 1: 15 kWh, 73-108 V
    assert d.gear_efficiency == d.inverter_efficiency == 0.95 and DEFAULT.auxiliary.power_w == 400  # Section 5
    assert b.nominal_voltage_v == 90  # V_norm, Section 4.2
    assert 125 * d.gear_ratio * d.gear_efficiency == pytest.approx(1337, abs=1e-9)  # Table 4 over Table 5


def test_the_derived_top_speed_is_tables_3_wheel_speed_scaled_to_the_motors_top():
    # Table 3: 377 wheel rpm at 47 km/h; the motor's 4400 rpm through the gear, as a wheel speed
    wheel_rpm = DEFAULT.motor.max_speed_rpm / DEFAULT.driveline.gear_ratio
    top = vehicle_file.derived_figures(DEFAULT)["top_speed_kmh"]["value"]
    assert top == pytest.approx(47 * wheel_rpm / 377, rel=0.003)  # 377 is rounded to the rpm


def test_a_vehicles_hash_is_of_its_values_not_of_its_comments_or_layout(tmp_path):
    path = tmp_path / "copy.toml"
    path.write_text("# a comment\n\n" + SHUTTLE.replace(" = ", "=").replace("mass_kg=3500.0", "mass_kg=3500"))
    assert vehicle_file.load(path).sha == DEFAULT.sha
    path.write_text(_edited("mass_kg = ", "mass_kg = 3501.0"))
    assert vehicle_file.load(path).sha != DEFAULT.sha


def test_every_shipped_vehicle_passes_vehicle_check(capsys):
    code, out, err = _run(capsys, "vehicle", "check")
    assert code == EXIT_OK, err
    assert len(out.splitlines()) == len(vehicle_file.shipped_names()) and "shuttle: ok" in out


def test_vehicle_file_reaches_the_run_and_its_json(capsys, tmp_path):
    heavy = tmp_path / "heavy.toml"
    heavy.write_text(_edited("name = ", 'name = "heavy"').replace("mass_kg = 3500.0", "mass_kg = 4200.0"))
    runs = {}
    for ref in ("shuttle", str(heavy)):
        code, out, err = _run(capsys, "sim", "--vehicle", ref, "--duration", "60", "--strategy", "uniform", "--json")
        assert code == EXIT_OK, err
        runs[ref] = json.loads(out)
    assert runs["shuttle"]["vehicle"] == {"name": "shuttle", "sha": DEFAULT.sha}
    assert runs[str(heavy)]["vehicle"]["name"] == "heavy"
    shuttle_kj, heavy_kj = (runs[r]["strategies"]["uniform"]["energy_kj"] for r in ("shuttle", str(heavy)))
    assert heavy_kj > 1.1 * shuttle_kj  # 20 % more mass to accelerate on the cycle's first minute


def test_the_schema_the_command_prints_is_the_codes_and_is_the_documentations_page(capsys):
    from docs._ext.generated_pages import vehicle_schema_markdown  # the site's page (tests/test_docs.py builds it)

    code, out, _ = _run(capsys, "vehicle", "schema")
    assert code == EXIT_OK
    assert vehicle_schema_markdown() == out
    for field in ("mass_kg", "gear_ratio", "internal_resistance_ohm", "soc_derate_band", "kp_per_s", "power_w"):
        assert f"| `{field}` |" in out


BAD_FILES = [
    ("unknown key", _edited("mass_kg = ", "masss_kg = 3500.0"), "[vehicle] masss_kg: unknown key"),
    ("wrong unit", _edited("mass_kg = ", "mass_t = 3.5"), "[vehicle] mass_t: unknown key"),
    ("missing key", _edited("mass_kg = ", ""), "[vehicle] mass_kg: missing"),
    ("text", _edited("mass_kg = ", 'mass_kg = "heavy"'), "[vehicle] mass_kg: must be a number, got text"),
    ("boolean", _edited("pole_pairs = ", "pole_pairs = true"), "[motor] pole_pairs: must be a whole number"),
    ("float for int", _edited("pole_pairs = ", "pole_pairs = 6.0"), "[motor] pole_pairs: must be a whole number"),
    ("zero mass", _edited("mass_kg = ", "mass_kg = 0"), "[vehicle] mass_kg: must be > 0, got 0"),
    ("negative mass", _edited("mass_kg = ", "mass_kg = -5.0"), "[vehicle] mass_kg: must be > 0, got -5.0"),
    ("efficiency", _edited("gear_efficiency = ", "gear_efficiency = 1.2"), "gear_efficiency: must be within (0, 1]"),
    ("zero efficiency", _edited("inverter_efficiency", "inverter_efficiency = 0"), "must be within (0, 1], got 0"),
    ("gear", _edited("gear_ratio = ", "gear_ratio = 0.0"), "[driveline] gear_ratio: must be > 0"),
    ("NaN", _edited("mass_kg = ", "mass_kg = nan"), "[vehicle] mass_kg: must be finite, got nan"),
    ("inf", _edited("ra_ohm = ", "ra_ohm = inf"), "[motor] ra_ohm: must be finite, got inf"),
    ("array", _edited("mass_kg = ", "mass_kg = [3500.0]"), "mass_kg: must be a number, got an array"),
    ("not an array", _edited("ocv_v = ", "ocv_v = 90.0"), "[battery] ocv_v: must be an array of numbers"),
    ("text in array", _edited("ocv_v = ", 'ocv_v = [73.0, "x"]'), "[battery] ocv_v[1]: must be a number"),
    ("NaN in array", _edited("ocv_v = ", "ocv_v = [73.0, nan]"), "[battery] ocv_v[1]: must be finite"),
    ("lengths", _edited("ocv_v = ", "ocv_v = [73.0, 108.0]"), "[battery] ocv_v: must have one voltage per ocv_soc"),
    (
        "SOC axis",
        _edited("ocv_soc = ", "ocv_soc = [0.0, 0.10, 0.05, 0.20, 0.30, 0.40, 0.50, 0.60, 0.70, 0.80, 0.90, 1.00]"),
        "[battery] ocv_soc: must increase strictly from 0 to 1",
    ),
    (
        "OCV falls",
        _edited("ocv_v = ", "ocv_v = [73.0, 77.0, 79.5, 82.05, 84.3, 86.6, 85.0, 91.2, 94.0, 97.4, 101.8, 108.0]"),
        "[battery] ocv_v: must not decrease with SOC",
    ),
    ("SOC range", _edited("soc_floor = ", "soc_floor = 1.5"), "[battery] soc_floor: must be within [0, 1]"),
    ("window", _edited("soc_floor = ", "soc_floor = 0.9"), "[battery] soc_ceiling: must leave room above soc_floor"),
    ("voltages", _edited("min_voltage_v = ", "min_voltage_v = 120.0"), "[battery] max_voltage_v: must be above"),
    ("V_norm", _edited("nominal_voltage_v = ", "nominal_voltage_v = 150.0"), "nominal_voltage_v: must be within"),
    ("pack floor", _edited("min_voltage_v = ", "min_voltage_v = 80.0"), "[battery] min_voltage_v: must be below"),
    ("curb", _edited("curb_mass_kg = ", "curb_mass_kg = 4000.0"), "[vehicle] curb_mass_kg: must be at most"),
    ("top speed", _edited("max_speed_rpm = ", "max_speed_rpm = 4420.0"), "max_speed_rpm: must be a multiple of the"),
    ("auxiliary", _edited("power_w = ", "power_w = 1e6"), "[auxiliary] power_w: 1e+06 W is more than the pack"),
    ("section", SHUTTLE.replace("[driver]", "[drivers]"), "drivers: unknown key"),
    ("missing section", SHUTTLE.split("[auxiliary]")[0], "[auxiliary]: missing section"),
    ("schema", _edited("schema = ", "schema = 3"), "schema: must be 2"),
    ("schema true", _edited("schema = ", "schema = true"), "schema: must be 2"),
    ("schema 1 with a key of 2", _edited("schema = ", "schema = 1"), "[driveline] driven_axles: new in schema 2"),
    ("name", _edited("name = ", 'name = "Shuttle Bus"'), "name: must be the vehicle's name"),
    ("multi-line", _edited("description = ", 'description = "a\\nb"'), "description: must be one line"),
    ("syntax", SHUTTLE.replace("mass_kg = 3500.0", "mass_kg = = 3500.0", 1), "not TOML: "),
]


@pytest.mark.parametrize(("content", "needle"), [pytest.param(c, n, id=i) for i, c, n in BAD_FILES])
def test_a_bad_vehicle_file_is_one_line_naming_the_file_key_and_rule(capsys, tmp_path, content, needle):
    path = tmp_path / "bad.toml"
    path.write_text(content, encoding="utf-8")
    code, out, err = _run(capsys, "vehicle", "check", str(path))
    assert code == EXIT_BAD_INPUT and out == ""
    assert len(err.strip().splitlines()) == 1 and str(path) in err and needle in err, err


@pytest.mark.parametrize(
    ("data", "needle"),
    [
        (b"\xef\xbb\xbf" + SHUTTLE.encode(), "byte-order mark"),
        (SHUTTLE.encode("utf-16"), "not UTF-8"),
        (b"", "schema: must be 2"),
    ],
)
def test_a_vehicle_file_that_is_not_utf8_toml_is_one_line(capsys, tmp_path, data, needle):
    path = tmp_path / "bad.toml"
    path.write_bytes(data)
    code, _out, err = _run(capsys, "vehicle", "check", str(path))
    assert code == EXIT_BAD_INPUT and len(err.strip().splitlines()) == 1 and needle in err, err


def test_a_motor_whose_map_cannot_be_built_is_refused_naming_the_node(capsys, tmp_path):
    path = tmp_path / "fast.toml"
    path.write_text(_edited("max_speed_rpm = ", "max_speed_rpm = 20000.0"))  # past the back-EMF at 68 V
    code, _out, err = _run(capsys, "vehicle", "check", str(path))
    assert code == EXIT_BAD_INPUT and len(err.strip().splitlines()) == 1, err
    assert str(path) in err and "[motor]: no motoring torque at" in err


VEHICLE_VERBS = ["sim", "compare", "plant", "ecu", "replay", "faults", "sweep", "report", "sizing", "maps", "tables",
                 "ecu-check", "fit-motor"]  # fmt: skip


@pytest.mark.parametrize("verb", VEHICLE_VERBS)
def test_every_vehicle_verb_refuses_a_bad_vehicle_before_writing_anything(capsys, tmp_path, verb):
    path = tmp_path / "bad.toml"
    path.write_text(_edited("mass_kg = ", "mass_kg = -1.0"))
    out_dir = tmp_path / "out"
    extra = ["--out", str(out_dir)] if verb in ("maps", "tables", "ecu-check", "report") else []
    extra += [str(tmp_path / "none.log")] if verb == "replay" else []
    code, _out, err = _run(capsys, verb, "--vehicle", str(path), *extra)
    assert code == EXIT_BAD_INPUT and len(err.strip().splitlines()) == 1 and "[vehicle] mass_kg" in err, err
    assert not out_dir.exists()


def test_an_unknown_vehicle_name_lists_the_shipped_ones(capsys):
    code, _out, err = _run(capsys, "sim", "--vehicle", "bus12", "--duration", "1")
    assert code == EXIT_BAD_INPUT and "unknown vehicle 'bus12' (shipped: " in err and "shuttle" in err


def test_a_missing_vehicle_file_is_one_line(capsys, tmp_path):
    code, _out, err = _run(capsys, "vehicle", "show", str(tmp_path / "none.toml"))
    assert code == EXIT_BAD_INPUT and "vehicle file not found" in err and len(err.strip().splitlines()) == 1


def test_the_bus_log_header_names_the_vehicle_and_its_hash(capsys, tmp_path):
    log = tmp_path / "run.asc"
    code, _out, err = _run(capsys, "compare", "--duration", "1", "--strategy", "uniform", "--log", str(log))
    assert code == EXIT_OK, err
    head = log.read_text().splitlines()[:8]
    assert any(f"shuttle-hil vehicle shuttle, sha {DEFAULT.sha}" in line for line in head), head


def test_a_sweep_over_two_vehicles_gives_each_its_rows_and_its_own_defaults(capsys, tmp_path):
    heavy = tmp_path / "heavy.toml"
    text = _edited("name = ", 'name = "heavy"').replace(
        "internal_resistance_ohm = 0.010", "internal_resistance_ohm = 0.020"
    )
    heavy.write_text(text.replace("power_w = 400.0", "power_w = 900.0"))
    out = tmp_path / "sweep.csv"
    argv = ["sweep", "--duration", "30", "--vehicle", "shuttle", "--vehicle", str(heavy), "--workers", "1",
            "--out", str(out), "--quiet"]  # fmt: skip
    assert main(argv) == EXIT_OK
    rows = list(csv.DictReader(out.open()))
    got = {(r["vehicle"], r["strategy"]): (float(r["aux_w"]), float(r["battery_r_mohm"])) for r in rows}
    assert got == {(v, s): load for v, load in (("shuttle", (400.0, 10.0)), ("heavy", (900.0, 20.0)))
                   for s in ("uniform", "vnorm", "vdclink")}  # fmt: skip


def test_vehicle_show_json_has_the_values_and_the_derived_figures(capsys):
    code, out, _ = _run(capsys, "vehicle", "show", "shuttle", "--json")
    doc = json.loads(out)
    assert code == EXIT_OK and doc["sha"] == DEFAULT.sha and doc["values"]["vehicle"]["mass_kg"] == 3500.0
    assert doc["derived"]["pack_energy_kwh"]["value"] == 15.0
    # Table 4's unit peak wheel torque, 1337 Nm, from the rated 125 Nm: the dq model's peak is within 2 % of it
    assert doc["derived"]["peak_wheel_torque_nm"]["value"] / 4 == pytest.approx(1337, rel=0.02)


def test_a_schema_1_file_is_read_as_a_motor_in_each_wheel_of_both_axles(tmp_path):
    """Schema 1 (before [driveline] driven_axles and motors_per_axle) had one layout: the shuttle written in it,
    without the two keys, is the shuttle, to its hash."""
    old = _edited("schema = ", "schema = 1")
    old = re.sub(r"^(driven_axles|motors_per_axle) = .*\n", "", old, flags=re.MULTILINE)
    path = tmp_path / "old.toml"
    path.write_text(old, encoding="utf-8")
    spec, shuttle = vehicle_file.load(str(path)), vehicle_file.load("shuttle")
    assert "motors_per_axle" not in old and spec.params == shuttle.params and spec.sha == shuttle.sha
