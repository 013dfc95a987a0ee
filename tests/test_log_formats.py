"""Bus logs that other tools read right: every format python-can writes, can-utils' converters and python-can's
logconvert, checked against the candump log's text (frame count, first and last time stamps, every payload)."""

from __future__ import annotations

import gzip
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import can
import numpy as np
import pytest

from dbc import database
from firmware_model.calibration import CALIBRATION
from firmware_model.config import VDCLINK
from firmware_model.vcu import Vcu
from hil.bench.buslog import FORMATS, BusLog, LogError, matches
from hil.bench.run import run_in_process
from hil.bench.signal_export import FORMATS as SIGNAL_FORMATS
from hil.cli.main import main
from plant.params import DEFAULT

EPOCH = 1797613200  # 2026-12-18 17:00:00 UTC; after noon: can-utils' asc2log reads only an am/pm date's pm half
SECONDS = 2.0
STEP_S = 0.01
READABLE = tuple(f for f in FORMATS if f != ".txt")  # python-can reads back all but its human-readable .txt
WITH_DIRECTION = (".asc", ".blf", ".log", ".mf4", ".trc")  # the formats that store Tx/Rx
CANDUMP = re.compile(r"^\((\d+\.\d{6})\) (\S+) ([0-9A-F]{3})#([0-9A-F]*) ([TR])$")
CAN_UTILS = pytest.mark.skipif(
    shutil.which("log2asc") is None or shutil.which("asc2log") is None,
    reason="can-utils not installed (apt install can-utils)",
)


def _en_us_locale() -> bool:
    out = subprocess.run(["locale", "-a"], capture_output=True, text=True, check=False).stdout.split()
    return any(name.lower().startswith("en_us") for name in out)


@pytest.fixture(scope="module")
def written(manhattan, loss_map, tmp_path_factory) -> dict[str, tuple[Path, int]]:
    """One short lockstep run per format (each the same run), starting at EPOCH: {suffix: (path, frames)}."""
    out = tmp_path_factory.mktemp("logs")
    mp = pytest.MonkeyPatch()
    mp.setenv("SOURCE_DATE_EPOCH", str(EPOCH))
    mp.setenv("TZ", "UTC")  # the ASC header's date is local time: 05:00 pm here
    time.tzset()
    try:
        runs = {}
        for suffix in (*FORMATS, ".asc.gz", ".log.gz"):
            path = out / f"bus{suffix}"
            hil = run_in_process(
                manhattan.truncated(SECONDS), "vdclink", Vcu(CALIBRATION, VDCLINK), "fixed", DEFAULT, loss_map,
                log_path=path,
            )  # fmt: skip
            runs[suffix] = (path, hil.timing["log"]["frames"])
            assert hil.timing["log"] == {"path": str(path), "frames": runs[suffix][1], "start_unix_s": EPOCH}
    finally:
        mp.undo()
        time.tzset()
    return runs


def _candump(text: str) -> list[tuple[float, int, bytes, bool]]:
    """A candump log's frames, read by this test alone: (time stamp, ID, payload, is_rx)."""
    frames = []
    for line in text.splitlines():
        m = CANDUMP.match(line)
        assert m, f"not a candump line: {line!r}"
        frames.append((float(m[1]), int(m[3], 16), bytes.fromhex(m[4]), m[5] == "R"))
    return frames


def _python_can(path: Path) -> list[tuple[float, int, bytes, bool]]:
    """python-can's reader of the suffix; ASC with its absolute time stamps (by default it gives them from the
    measurement's start)."""
    if ".asc" in path.suffixes:
        file = gzip.open(path, "rt") if path.suffix == ".gz" else str(path)
        reader = can.ASCReader(file, relative_timestamp=False)
    else:
        reader = can.LogReader(str(path))
    return [(m.timestamp, m.arbitration_id, bytes(m.data), m.is_rx) for m in reader]


@pytest.fixture(scope="module")
def reference(written) -> list[tuple[float, int, bytes, bool]]:
    path, count = written[".log"]
    frames = _candump(path.read_text())
    assert len(frames) == count > 0
    return frames


def _same(frames, reference, direction: bool = True, offset_s: float = 0.0) -> None:
    assert len(frames) == len(reference)
    for got, want in zip(frames, reference, strict=True):
        assert abs(got[0] - want[0] - offset_s) < 1e-6 and got[1:3] == want[1:3], (got, want)
        if direction:
            assert got[3] == want[3], (got, want)


def test_the_candump_log_starts_at_its_wall_clock_start_and_advances_by_the_10_ms_steps(reference):
    assert reference[0][0] == EPOCH
    assert reference[-1][0] == pytest.approx(EPOCH + SECONDS - STEP_S, abs=1e-6)
    steps = [(t - EPOCH) / STEP_S for t, *_ in reference]
    assert all(abs(k - round(k)) < 1e-3 for k in steps)  # on the 10 ms grid (to the microsecond printed)


@pytest.mark.parametrize("suffix", [*READABLE, ".asc.gz", ".log.gz"])
def test_every_format_python_can_writes_reads_back_with_the_frames_time_stamps_and_payloads(written, reference, suffix):
    path, count = written[suffix]
    assert count == len(reference)
    _same(_python_can(path), reference, direction=suffix.split(".")[1] in {s[1:] for s in WITH_DIRECTION})


def test_the_asc_header_dates_are_the_log_start(written):
    head = written[".asc"][0].read_text().splitlines()[:6]
    assert head[0] == "date Fri Dec 18 05:00:00.000 pm 2026"
    assert "Begin Triggerblock Fri Dec 18 05:00:00.000 pm 2026" in head
    assert any("lockstep clock" in line for line in head)


@CAN_UTILS
def test_can_utils_log2asc_converts_the_candump_log_and_python_can_reads_it_back_exactly(written, reference, tmp_path):
    asc = tmp_path / "bus.asc"
    subprocess.run(["log2asc", "-I", str(written[".log"][0]), "-O", str(asc), "can0"], check=True)
    text = asc.read_text()
    assert text.count("date ") == 1 and text.count("base hex") == 1  # one banner, not one per second
    _same(_python_can(asc), reference)


@CAN_UTILS
@pytest.mark.skipif(not _en_us_locale(), reason="asc2log reads an am/pm date only with the en_US locale (locale-gen)")
def test_can_utils_asc2log_converts_the_asc_log_back_to_the_candump_frames(written, reference):
    done = subprocess.run(
        ["asc2log", "-I", str(written[".asc"][0])], capture_output=True, text=True, check=True, env={"TZ": "UTC"}
    )
    frames = _candump(done.stdout)
    # can-utils 2020.11's get_date leaves struct tm's tm_isdst uninitialised: mktime then puts the start an hour
    # early at random; the times from the start are exact
    offset = frames[0][0] - reference[0][0]
    assert offset in (0.0, -3600.0)
    _same(frames, reference, offset_s=offset)


@pytest.mark.parametrize("chain", [(".blf", ".mf4"), (".trc", ".blf"), (".csv",), (".asc",)])
def test_python_can_logconvert_carries_the_frames_through_other_formats(written, reference, tmp_path, chain):
    src = written[".log"][0]
    for i, suffix in enumerate((*chain, ".log")):
        dst = tmp_path / f"step{i}{suffix}"
        subprocess.run([sys.executable, "-m", "can.logconvert", str(src), str(dst)], check=True, capture_output=True)
        src = dst
    # logconvert reads an ASC with python-can's default, time from the measurement's start
    offset = -EPOCH if ".asc" in chain else 0.0
    _same(_candump(src.read_text()), reference, direction=".csv" not in chain, offset_s=offset)


def test_log_filters_keep_only_matching_frames_as_python_can_filters_do():
    f = [{"can_id": 0x100, "can_mask": 0x7FC}]
    assert [i for i in (0xFF, 0x100, 0x103, 0x104) if matches(i, f)] == [0x100, 0x103]
    inverted = [{"can_id": 0x100, "can_mask": 0x7FF, "invert": True}]
    assert [i for i in (0x100, 0x101) if matches(i, inverted)] == [0x101]
    assert matches(0x7F0, [])


def test_an_unknown_log_suffix_or_a_bad_epoch_is_one_line(tmp_path, monkeypatch):
    with pytest.raises(LogError, match=r"suffix must be one of \.asc"):
        BusLog(tmp_path / "bus.xyz")
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "yesterday")
    with pytest.raises(LogError, match="SOURCE_DATE_EPOCH must be whole seconds"):
        BusLog(tmp_path / "bus.log")


@pytest.fixture(scope="module")
def series(tmp_path_factory) -> dict[str, Path]:
    """The time series of one short run, in each format, through the command."""
    out = tmp_path_factory.mktemp("signals")
    paths = {}
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("SOURCE_DATE_EPOCH", str(EPOCH))
        for suffix in SIGNAL_FORMATS:
            paths[suffix] = out / f"run{suffix}"
            argv = ["compare", "--duration", str(SECONDS), "--strategy", "vdclink", "--quiet"]
            assert main([*argv, "--signals", str(paths[suffix])]) == 0
    return paths


def test_the_time_series_opens_in_asammdf_with_every_dbc_signal_and_the_plant_traces(series, reference):
    from asammdf import MDF

    mdf = MDF(str(series[".mf4"]))
    assert mdf.start_time.timestamp() == EPOCH
    names = set(mdf.channels_db)
    wanted = {f"{m.name}.{s.name}" for m in database().messages for s in m.signals}
    assert wanted <= names and {"plant.speed_kmh", "plant.v_dc", "plant.gamma"} <= names
    bus_vdc, plant_vdc = mdf.get("BMS_STATUS.Bms_PackVoltage"), mdf.get("plant.v_dc")
    assert bus_vdc.unit == "V" and len(bus_vdc.samples) == len(plant_vdc.samples) == round(SECONDS / STEP_S)
    # the bus carries the plant's V_dc rounded to the signal's 0.01 V (the DBC's scale)
    assert np.max(np.abs(bus_vdc.samples - plant_vdc.samples)) <= 0.005 + 1e-9
    status = [r for r in reference if r[1] == 0x110]
    assert bus_vdc.timestamps[-1] == pytest.approx(status[-1][0] - EPOCH, abs=1e-6)  # the log prints us


def test_the_time_series_as_parquet_and_csv_hold_the_same_samples(series):
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    parquet = pq.read_table(series[".parquet"]).to_pydict()
    csv = pacsv.read_csv(series[".csv"]).to_pydict()
    assert list(parquet) == list(csv) == ["time_s", "channel", "value", "unit"]
    assert parquet["channel"] == csv["channel"] and len(parquet["value"]) > 10_000
    assert np.allclose(parquet["value"], csv["value"], rtol=0, atol=0) and np.allclose(parquet["time_s"], csv["time_s"])


def test_a_time_series_of_an_unknown_format_is_one_line(capsys, tmp_path):
    assert main(["compare", "--duration", "1", "--signals", str(tmp_path / "run.xlsx")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--signals" in err and ".mf4, .parquet, .csv" in err


def test_a_time_series_into_a_missing_directory_is_refused_before_the_run(capsys, tmp_path, monkeypatch):
    import hil.bench.run as bench_run

    def never(*args, **kwargs):
        raise AssertionError("the run started")

    monkeypatch.setattr(bench_run, "PlantNode", never)
    path = tmp_path / "no" / "such" / "run.mf4"
    assert main(["compare", "--duration", "1", "--strategy", "vdclink", "--signals", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"--signals {path}: no directory" in err, err


@pytest.mark.parametrize(
    ("column", "value", "says"),
    [("ts", None, "has no time stamp (it reads None)"), ("ts", "abc", "has no time stamp (it reads 'abc')"),
     ("arbitration_id", None, "has no 11-bit identifier (it reads None)"),
     ("arbitration_id", 0x800, "has no 11-bit identifier (it reads 2048)")],
)  # fmt: skip
def test_a_log_row_that_is_no_frame_a_bus_carries_is_a_damaged_log_in_one_line(
    written, tmp_path, capsys, column, value, says
):
    """python-can's SQLite reader hands on a row of NULLs as a frame stamped None (found by the logs fuzz harness:
    replay then compared it and reported the firmware as differing); every reader's frames are checked."""
    import sqlite3

    path = tmp_path / "bus.db"
    shutil.copy(written[".db"][0], path)
    with sqlite3.connect(path) as db:
        db.execute(f"UPDATE messages SET {column} = ? WHERE rowid = 7", (value,))
    assert main(["replay", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"bus.db: a damaged log: frame 7 {says}" in err and len(err.strip().splitlines()) == 1, err


def test_a_reader_error_that_holds_the_files_bytes_is_still_one_line(tmp_path, capsys):
    """asammdf's message quotes the file's version field, a newline in it (found by the logs fuzz harness)."""
    path = tmp_path / "bad.mf4"
    path.write_bytes(b"MDF     1.\n")
    assert main(["replay", str(path)]) == 2
    err = capsys.readouterr().err
    assert "cannot read the log: MdfException" in err and len(err.strip().splitlines()) == 1, err


def _script() -> str:
    return str(Path(sys.executable).with_name("shuttle-hil"))


def test_a_blf_object_of_size_0_is_a_damaged_log_not_a_reader_that_never_ends(tmp_path):
    """python-can's BLF reader steps from object to object by their sizes: one of 0 bytes kept it in place for ever,
    printing a warning each turn (found by the logs fuzz harness; python-can issues #1581, #1584)."""
    path = tmp_path / "bus.blf"
    with can.BLFWriter(str(path), compression_level=0) as writer:  # objects uncompressed: their sizes at hand
        for i in range(4):
            writer.on_message_received(can.Message(timestamp=1.0 + i, arbitration_id=0x100 + i, data=[i] * 8))
    data = bytearray(path.read_bytes())
    objects = [m.start() for m in re.finditer(b"LOBJ", data)]  # the container, then its frames
    data[objects[2] + 8 : objects[2] + 12] = bytes(4)  # the second frame's object size
    path.write_bytes(data)
    done = subprocess.run([_script(), "replay", str(path)], capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 2 and "an object of 0 bytes" in done.stderr, done.stderr[-500:]
    assert len(done.stderr.strip().splitlines()) == 1, done.stderr[-500:]


@pytest.mark.parametrize("size", [0, 15])
def test_a_blf_container_smaller_than_its_header_is_a_damaged_log_not_a_short_one(tmp_path, capsys, size):
    """The file's own objects (containers) are stepped over by their sizes too: one of 15 bytes had python-can's
    reader take the rest of the file as it, and a 6-frame log replayed as 3 frames without a word (found by a
    review of the fix above); one of 0 was read as a torn last object."""
    path = tmp_path / "bus.blf"
    with can.BLFWriter(str(path), max_container_size=80) as writer:  # a container per frame or two
        for i in range(6):
            writer.on_message_received(can.Message(timestamp=1.0 + i, arbitration_id=0x100 + i, data=[i] * 8))
    data = bytearray(path.read_bytes())
    first = data.index(b"LOBJ")  # the first container: the file's header ends there
    data[first + 8 : first + 12] = size.to_bytes(4, "little")
    path.write_bytes(data)
    assert main(["replay", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"an object of {size} bytes" in err and len(err.strip().splitlines()) == 1, err


def test_a_damaged_unfinalised_mf4_is_one_line_and_leaves_nothing_in_the_temporary_folder(written, tmp_path):
    """asammdf reads an unfinalised MF4 (ASAM MDF 4.1: its identification block's flags) from a copy in the
    temporary folder: a failed read left the copy there, and the half-made reader printed a traceback when it was
    collected (found by the logs fuzz harness)."""
    path = tmp_path / "bus.mf4"
    data = bytearray(written[".mf4"][0].read_bytes()[:400])  # cut: damaged
    data[0:8], data[60:62] = b"UnFinMF ", (1).to_bytes(2, "little")  # "unfinalised: cycle counters not updated"
    path.write_bytes(data)
    (tmp := tmp_path / "tmp").mkdir()
    env = {**os.environ, "TMPDIR": str(tmp)}
    done = subprocess.run([_script(), "replay", str(path)], capture_output=True, text=True, timeout=120,
                          check=False, env=env)  # fmt: skip
    assert done.returncode == 2 and "cannot read the log" in done.stderr, done.stderr[-800:]
    assert len(done.stderr.strip().splitlines()) == 1, done.stderr[-800:]
    assert list(tmp.iterdir()) == []
