"""Bad input from a careless or hostile user: one clear line and exit 2, or a defined behaviour (issue: 24 defects)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from hil.cli.main import EXIT_BAD_INPUT, main
from plant.cycle import MAX_DURATION_S, MAX_SPEED_KMH, Cycle, CycleError


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["faults", "--faults", ""], "names no fault"),  # D8
        (["faults", "--faults", ",,"], "names no fault"),
        (["compare", "--bitrate", "0", "--duration", "1"], "--bitrate must be at least 1"),  # D9
        (["compare", "--bitrate", "-500000", "--duration", "1"], "--bitrate must be at least 1"),
        (["codegen", "--out", ""], "--out must name a directory"),  # D11
        (["maps", "--out", "  "], "--out must name a directory"),
        (["plant", "--peer-timeout", "-1"], "--peer-timeout must be positive"),  # D22
        (["ecu", "--peer-timeout", "0"], "--peer-timeout must be positive"),
        (["sim", "--battery-r-mohm", "1e6", "--duration", "5"], "--battery-r-mohm must be more than 0"),  # D21
        (["sim", "--battery-r-mohm", "0", "--duration", "5"], "more than 0 and at most 1000 mOhm (a pack has"),
        (["sim", "--duration", "0.005"], "at least one step"),  # D13, D17
        (["compare", "--duration", "0.001"], "at least one step"),
        (["sweep", "--soc0", "0:1:1e-320"], "has more than 100000 values"),  # issue 32: an infinite count
        (["sweep", "--aux-w", "0:1e308:1e-10"], "has more than 100000 values"),
        (["sweep", "--soc0", "0:1:0.000001"], "has more than 100000 values"),
        (["sweep", "--cycle", "", "--out", "x.csv"], "the sweep has no cycle"),  # issue 32: an IndexError
        (["sweep", "--cycle", ""], "the sweep has no cycle"),  # and "0 runs" without --out
        (["sim", "--aux-w", "1_00", "--duration", "1"], "--aux-w must be a number, got '1_00'"),  # float() takes it
        (["sweep", "--aux-w", "1_00", "--duration", "30"], "--aux-w must be A,B,..."),
        (["sweep", "--soc0", "0.2:0.3:1_0"], "--soc0 must be A,B,..."),
        (["compare", "--filter", "1_00:7FC", "--duration", "1"], "--filter must be ID:MASK or ID~MASK in hex"),
        (["compare", "--filter", "100:7_FC", "--duration", "1"], "--filter must be ID:MASK or ID~MASK in hex"),
        (["compare", "--log", "r.mf4.gz", "--duration", "1"], "cannot write .mf4 through gzip"),  # an OSError
        (["sweep", "--duration", "5"], "manhattan's 5 s drive 0 km"),  # an empty table, without a word
        (["sweep", "--duration", "30", "--tables", "coarse-x2"], "is the fixed controller's"),  # silently ignored
        (["sweep", "--duration", "30", "--workers", "2", "--scheduler", "tcp://127.0.0.1:9"], "give one of them"),
        (["sweep", "--duration", "30", "--out", "no/such/dir/x.csv"], "no directory no/such/dir to write into"),
        (["sweep", "--duration", "30", "--figure", "no/such/dir/f.png"], "no directory no/such/dir"),
    ],
)
def test_a_bad_flag_is_one_line_naming_it_with_exit_2(capsys, argv, needle):
    code, _out, err = _run(capsys, *argv)
    assert code == EXIT_BAD_INPUT, err
    assert len(err.strip().splitlines()) == 1 and needle in err


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        ("time_s,speed_kmh\n0,0\n1_0,5\n", "not a number"),  # D10: float() would read 10
        ("time_s,speed_kmh\n0,0\n10,1e308\n", f"within 0..{MAX_SPEED_KMH:g} km/h"),  # D5, D14
        ("time_s,speed_kmh\n0,0\n200000,10\n", f"more than the {MAX_DURATION_S:g} s"),  # D16
        ("time_s,speed_kmh\n0,0\n0.004,1\n", "less than one 10 ms step"),  # D13, D17
    ],
)
def test_a_bad_cycle_file_is_one_line_with_exit_2(capsys, tmp_path, content, needle):
    path = tmp_path / "cycle.csv"
    path.write_text(content)
    for verb in ("sim", "compare"):
        code, _out, err = _run(capsys, verb, "--cycle-file", str(path))
        assert code == EXIT_BAD_INPUT and len(err.strip().splitlines()) == 1 and needle in err, err


def test_what_is_not_a_regular_cycle_file_or_is_too_big_is_refused_without_reading_it(capsys, tmp_path):
    """/dev/zero was read until the machine ran out of memory (issue 32): a device, a FIFO, a directory or a file
    bigger than any cycle is refused before it is read."""
    import os

    from plant.cycle import MAX_FILE_BYTES

    fifo, big = tmp_path / "fifo", tmp_path / "big.csv"
    os.mkfifo(fifo)
    with big.open("wb") as f:
        f.truncate(MAX_FILE_BYTES + 1)  # sparse: no disk used
    for path, needle in (("/dev/zero", "not a regular file"), (fifo, "not a regular file"),
                         (tmp_path, "not a regular file"), (big, "more than a cycle")):  # fmt: skip
        code, _out, err = _run(capsys, "sim", "--cycle-file", str(path))
        assert code == EXIT_BAD_INPUT and len(err.strip().splitlines()) == 1 and needle in err, err


@pytest.mark.parametrize(
    "flags",
    [
        ["sim", "--vehicle", "{f}"],
        ["sim", "--vehicle", "{d}/mapped.toml"],
        ["report", "--faults-json", "{f}", "--out", "{d}/r"],
        ["diag", "--description", "{f}", "--read-dtc"],
    ],
    ids=["vehicle_file", "motor_table", "campaign_json", "diag_description"],
)
@pytest.mark.parametrize("kind", ["device", "fifo"])
def test_every_file_a_user_names_that_is_not_a_regular_file_is_refused_without_reading_it(
    capsys, tmp_path, flags, kind
):
    """`--vehicle /dev/zero` was read until the process held all the memory it could get, as the cycle was: a
    vehicle file, the motor table it names, a campaign report and a diagnostic description are read through
    `plant.user_files` (a device or a FIFO refused before it is opened: a FIFO with no writer would block)."""
    import os
    import shutil

    from plant import vehicle_file

    path = "/dev/zero" if kind == "device" else str(tmp_path / "fifo")
    if kind == "fifo":
        os.mkfifo(path)
    source = Path(vehicle_file.__file__).parent / "data" / "vehicles" / "shuttle-pm25.toml"
    text = source.read_text().replace('"mc_pm25_loss.csv"', f'"{path}"')
    shutil.copy(source.parent / "mc_pm25_envelope.csv", tmp_path)
    (tmp_path / "mapped.toml").write_text(text)
    code, _out, err = _run(capsys, *(f.format(f=path, d=tmp_path) for f in flags))
    assert code == EXIT_BAD_INPUT and len(err.strip().splitlines()) == 1 and "not a regular file" in err, err


def test_a_cycle_file_with_a_byte_order_mark_is_read(capsys, tmp_path):  # D18
    path = tmp_path / "cycle.csv"
    path.write_text("\ufefftime_s,speed_kmh\n0,0\n5,10\n10,0\n", encoding="utf-8")
    code, out, err = _run(capsys, "sim", "--cycle-file", str(path), "--strategy", "uniform", "--json")
    assert code == 0, err
    assert json.loads(out)["distance_km"] > 0


def test_a_cycle_with_nan_speeds_is_refused_by_the_library_too():  # D7
    with pytest.raises(CycleError, match="finite"):
        Cycle("made", np.array([0.0, 1.0, 2.0]), np.array([0.0, math.nan, 0.0]))


def test_json_is_strict_a_non_finite_figure_is_null_with_a_warning(capsys):  # D6
    code, out, err = _run(capsys, "sim", "--duration", "0.01", "--aux-w", "0", "--json")
    assert code == 0
    doc = json.loads(out, parse_constant=lambda c: pytest.fail(f"{c} is not JSON"))
    assert doc["strategies"]["uniform"]["km_per_kwh"] is None
    assert "printed as null: strategies.uniform.km_per_kwh" in err and len(err.strip().splitlines()) == 1


def test_compare_warns_on_stderr_in_text_output_as_sim_does(capsys, tmp_path):  # D2
    path = tmp_path / "fast.csv"
    path.write_text("time_s,speed_kmh\n0,0\n5,500\n6,0\n")
    code, out, err = _run(capsys, "compare", "--cycle-file", str(path), "--strategy", "uniform", "--quiet")
    assert code == 0 and "uniform" in out
    assert "shuttle-hil compare: warning:" in err


def test_report_refuses_an_output_path_that_is_a_file_before_any_run(capsys, tmp_path):  # D24
    target = tmp_path / "a-file"
    target.write_text("not a directory")
    code, out, err = _run(capsys, "report", "--out", str(target), "--quiet")
    assert code == EXIT_BAD_INPUT and "cannot write to" in err and not out


@pytest.fixture(scope="module")
def short_log(tmp_path_factory):
    """A lockstep log of one second of the cycle, in candump's format."""
    path = tmp_path_factory.mktemp("logs") / "run.log"
    assert main(["compare", "--strategy", "vdclink", "--duration", "1", "--log", str(path), "--quiet"]) == 0
    return path


def _damaged(tmp_path, name: str, text: str | bytes):
    path = tmp_path / name
    (path.write_bytes if isinstance(text, bytes) else path.write_text)(text)
    return path


def _short_frame(log: str) -> str:
    """The log with its 20th line's payload one byte short (a whole line, not the DBC's length)."""
    lines = log.splitlines(keepends=True)
    head, data = lines[20].rstrip("\n").rsplit("#", 1)
    payload, *flags = data.split(" ")
    lines[20] = f"{head}#{payload[:-2]}{' ' if flags else ''}{' '.join(flags)}\n"
    return "".join(lines)


def test_a_log_cut_inside_its_last_line_replays_up_to_its_last_whole_frame_and_says_so(capsys, tmp_path, short_log):
    text = short_log.read_text()  # D4, since issue 32: a torn tail is a killed writer's, not a damaged log
    path = _damaged(tmp_path, "cut.log", text[: text.rindex("#") + 7])
    code, out, err = _run(capsys, "replay", str(path))
    assert code == 0 and not err and "identical" in out
    assert "its last line is cut" in out and "read up to its last whole frame" in out


@pytest.mark.parametrize(
    ("name", "make", "needle"),
    [  # D19: a garbage line; D20: candump text named .asc; D15: not a BLF; short: a frame not the DBC's length
        ("short.log", _short_frame, "a damaged log: frame"),
        ("garbage.log", lambda log: log + "this is not a frame\n", "not a candump log line"),
        ("named.asc", lambda log: log, "holds no frames in the format its suffix names (.asc)"),
        ("text.blf", lambda log: log, "cannot read the log"),
    ],
)
def test_a_damaged_or_misnamed_log_is_one_line_with_exit_2_not_a_mismatch(capsys, tmp_path, short_log, name, make,
                                                                          needle):  # fmt: skip
    path = _damaged(tmp_path, name, make(short_log.read_text()))
    code, _out, err = _run(capsys, "replay", str(path))
    assert code == EXIT_BAD_INPUT, err
    assert len(err.strip().splitlines()) == 1 and needle in err


def test_a_blf_with_flipped_bytes_is_one_line_with_exit_2(capsys, tmp_path):  # D15
    path = tmp_path / "run.blf"
    assert main(["compare", "--strategy", "vdclink", "--duration", "1", "--log", str(path), "--quiet"]) == 0
    data = bytearray(path.read_bytes())
    for i in range(len(data) // 2, len(data) // 2 + 64):
        data[i] ^= 0xFF
    path.write_bytes(bytes(data))
    code, _out, err = _run(capsys, "replay", str(path))
    assert code == EXIT_BAD_INPUT and len(err.strip().splitlines()) == 1 and "Traceback" not in err, err


def test_the_whole_log_still_replays(capsys, short_log):
    code, out, _err = _run(capsys, "replay", str(short_log))
    assert code == 0 and "identical" in out


@pytest.mark.parametrize("field", ["drv_torque", "bms_voltage", "lim_discharge_power", "inv_speed"])
@pytest.mark.parametrize("value", [2**40, -(2**40), 2**31])
def test_the_c_vcu_treats_an_input_beyond_int32_as_the_python_model_does(vcu_c, field, value):  # D12
    from dataclasses import replace

    from firmware_model.calibration import CALIBRATION
    from firmware_model.config import VDCLINK
    from firmware_model.io import Inputs
    from firmware_model.vcu import Vcu
    from hil.ecu.host_c import CVcu

    python, c = Vcu(CALIBRATION, VDCLINK), CVcu(vcu_c, VDCLINK)
    good = Inputs(drv_ready=1, bms_voltage=8200, bms_soc=2000, rx_fresh=(1 << 8) - 1)
    bad = replace(good, **{field: [value] * 4 if field.startswith("inv_") else value})
    for inp in (good, bad, good):
        assert c.step(inp) == python.step(inp)


def test_an_ecu_alone_on_the_virtual_bus_is_told_why_it_hears_nothing(capsys):  # D23
    code, _out, err = _run(capsys, "ecu", "--peer-timeout", "0.3", "--quiet")
    assert code == 3 and len(err.strip().splitlines()) == 1
    assert "virtual bus joins the nodes of one process only" in err


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["sim", "--aux-w", "1e9", "--duration", "5"], "--aux-w 1e+09 W is more than the pack gives"),
        (["replay", "/tmp"], "not a file"),
        (["replay", "/dev/null"], "not a file"),
    ],
)
def test_more_bad_input_found_by_trying(capsys, argv, needle):
    code, _out, err = _run(capsys, *argv)
    assert code == EXIT_BAD_INPUT and len(err.strip().splitlines()) == 1 and needle in err, err


def test_replay_of_a_file_with_an_unknown_suffix_names_the_formats(capsys, tmp_path, short_log):
    path = tmp_path / "run.txt"
    path.write_text(short_log.read_text())
    code, _out, err = _run(capsys, "replay", str(path))
    assert code == EXIT_BAD_INPUT and "the suffix must be one of .asc, .blf, .csv, .db, .log, .mf4, .trc" in err


def test_a_cycle_longer_than_the_bound_is_refused_when_it_is_made():  # D16: before any step is run
    with pytest.raises(CycleError, match="more than the"):
        Cycle("long", np.array([0.0, MAX_DURATION_S + 1.0]), np.array([0.0, 10.0]))


@pytest.mark.parametrize("flag", ["--out", "--figure", "--signals"])
def test_an_output_that_is_a_directory_is_refused_before_any_run_and_nothing_is_written(capsys, tmp_path, flag):
    target = tmp_path / {"--out": "t.csv", "--figure": "f.png", "--signals": "s.csv"}[flag]
    target.mkdir()
    verb = "compare" if flag == "--signals" else "sweep"
    log = tmp_path / "r.asc"  # compare's per-strategy logs: none may be left behind
    extra = ["--log", str(log)] if verb == "compare" else ["--out", str(tmp_path / "rows.csv")]
    code, out, err = _run(capsys, verb, "--duration", "30", flag, str(target), *(extra if flag != "--out" else []))
    assert code == EXIT_BAD_INPUT and f"{target} is a directory" in err and len(err.strip().splitlines()) == 1, err
    assert sorted(p.name for p in tmp_path.iterdir()) == [target.name] and not out  # no run: no progress, no rows


def test_a_quiet_sweep_still_prints_its_result(capsys):
    code, out, _ = _run(capsys, "sweep", "--duration", "30", "--workers", "1", "--quiet")
    assert code == 0 and out.startswith("3 runs; km/kWh benefit") and "vdclink" in out


@pytest.mark.parametrize("epoch", ["99999999999999999", "-5", "253402300800"])
def test_a_source_date_epoch_no_log_can_hold_is_one_line_before_any_work(capsys, tmp_path, monkeypatch, epoch):
    monkeypatch.setenv("SOURCE_DATE_EPOCH", epoch)  # numpy's f2py failed on the first with an OSError
    code, _out, err = _run(capsys, "compare", "--log", str(tmp_path / "r.blf"), "--duration", "1")
    assert code == EXIT_BAD_INPUT and "SOURCE_DATE_EPOCH must be within 0..253402300799" in err, err
    assert len(err.strip().splitlines()) == 1 and not list(tmp_path.iterdir())


@pytest.mark.parametrize("verb", ["sim", "compare"])
def test_the_papers_whole_cycle_figures_are_not_set_beside_part_of_the_cycle(capsys, verb):
    code, out, _ = _run(capsys, verb, "--duration", "30", "--strategy", "vdclink", "--quiet")
    assert code == 0 and "2380.6" not in out and "paper, Table 6" not in out  # the whole cycle's figures
    assert "The paper's Table 6 is not shown: it is the whole cycle's (1089 s); this run drove its first 30 s." in out



@pytest.mark.parametrize("kind", ["device", "fifo", "large"])
def test_an_nv_image_that_is_not_a_small_regular_file_is_refused_and_left_as_it_was(capsys, tmp_path, kind):
    """`ecu --nv` names the file the DTC memory is written to (a file beside it renamed over it): `--nv /dev/null`
    run as root replaced the device with a regular file, and a large file named by mistake was read whole and
    then replaced. Each is refused before the ECU starts, and left as it was."""
    import os
    import stat

    path = tmp_path / "dtc.nv"
    if kind == "device":
        try:
            os.mknod(path, 0o666 | stat.S_IFCHR, os.makedev(1, 3))  # a /dev/null of its own
        except PermissionError:
            pytest.skip("mknod needs root")
    elif kind == "fifo":
        os.mkfifo(path)
    else:
        path.write_bytes(bytes(1 << 20))
    before = path.lstat()
    code, _out, err = _run(capsys, "ecu", "--controller", "c", "--nv", str(path), "--peer-timeout", "1")
    assert code == EXIT_BAD_INPUT and len(err.strip().splitlines()) == 1 and "--nv" in err, err
    after = path.lstat()
    assert (after.st_mode, after.st_ino, after.st_size) == (before.st_mode, before.st_ino, before.st_size)


@pytest.mark.parametrize("argv", [["a2l", "--out"], ["diag", "--describe"]], ids=["a2l_out", "diag_describe"])
def test_a_file_a_verb_writes_that_is_a_fifo_is_refused_instead_of_blocking(capsys, tmp_path, argv):
    """`a2l --out FIFO` (and `diag --describe FIFO`) opened the FIFO to write and waited for a reader for ever;
    they check their file as every other output is checked (`options.output_file`)."""
    import os
    import threading

    fifo = tmp_path / "out"
    os.mkfifo(fifo)
    opened = threading.Timer(60, lambda: os.close(os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)))  # unblocks a writer
    opened.start()
    try:
        code, _out, err = _run(capsys, *argv, str(fifo))
    finally:
        opened.cancel()
    assert code == EXIT_BAD_INPUT and "not a regular file" in err and len(err.strip().splitlines()) == 1, err
