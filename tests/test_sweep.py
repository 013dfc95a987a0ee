"""`shuttle-hil sweep` (`hil.batch.sweep`): each row is the run `sim` makes of its point, on any executor; the
table in CSV and Parquet; the grid's flags refused with one line when wrong."""

from __future__ import annotations

import csv
import json

import pytest

from hil.batch import sweep
from hil.batch.executor import Executor
from hil.batch.sweep import COLUMNS
from hil.cli.main import EXIT_BAD_INPUT, UsageError, main
from hil.cli.sweep import numbers
from plant.params import DEFAULT

DURATION = "60"


def _grid(manhattan, **changes) -> sweep.Grid:
    axes = {"vehicles": {"shuttle": DEFAULT}, "cycles": {"manhattan": manhattan.truncated(60.0)},
            "soc0": [0.2, 0.8], "aux_w": [400.0], "battery_r_mohm": [10.0], "idle_loss": ["paper"],
            "controller": ["float"], "strategy": ["uniform", "vdclink"]} | changes  # fmt: skip
    return sweep.Grid(**axes)


@pytest.mark.parametrize("controller", ["float", "fixed"])
def test_each_row_is_what_sim_reports_for_its_point(manhattan, controller, capsys):
    rows = sweep.run(_grid(manhattan, controller=[controller], battery_r_mohm=[20.0]), Executor(1))
    for soc in (0.2, 0.8):
        args = ["sim", "--duration", DURATION, "--soc0", str(soc), "--battery-r-mohm", "20", "--json"]
        assert main([*args, "--controller", controller]) == 0
        sim = json.loads(capsys.readouterr().out)["strategies"]
        for strategy in ("uniform", "vdclink"):
            [row] = [r for r in rows if r["soc0"] == soc and r["strategy"] == strategy]
            assert {k: row[k] for k in sim[strategy]} == sim[strategy], (soc, strategy)


def test_a_pool_gives_the_rows_one_process_gives(manhattan):
    grid = _grid(manhattan, idle_loss=["paper", "physical"])
    assert sweep.run(grid, Executor(2)) == sweep.run(grid, Executor(1))


def test_without_a_uniform_run_there_is_no_benefit_to_report(manhattan):
    rows = sweep.run(_grid(manhattan, strategy=["vdclink"], soc0=[0.5]), Executor(1))
    assert [r["benefit_pct"] for r in rows] == [None]


def test_ranges_include_their_stop_and_lists_keep_their_order():
    assert numbers("--soc0", "0.1:0.9:0.1") == [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9]
    assert numbers("--aux-w", "400,0,1000") == [400.0, 0.0, 1000.0]
    for bad in ("0.9:0.1:0.1", "0.1:0.9:0", "a,b", "1,nan", "0:1:1e-9"):
        with pytest.raises(UsageError):
            numbers("--soc0", bad)


def test_the_table_is_one_row_a_run_in_csv_and_in_parquet_alike_with_the_documented_columns(tmp_path):
    import pyarrow.parquet as pq

    args = ["sweep", "--duration", DURATION, "--soc0", "0.2,0.5", "--workers", "1", "--quiet"]
    assert main([*args, "--out", str(tmp_path / "s.csv"), "--figure", str(tmp_path / "b.png")]) == 0
    assert main([*args, "--out", str(tmp_path / "s.parquet")]) == 0
    with (tmp_path / "s.csv").open() as f:
        from_csv = list(csv.DictReader(f))
    from_parquet = pq.read_table(tmp_path / "s.parquet").to_pylist()
    assert len(from_csv) == len(from_parquet) == 6  # two SOCs x three strategies
    assert list(from_csv[0]) == list(from_parquet[0]) == list(COLUMNS)  # the documented columns, in order
    for a, b in zip(from_csv, from_parquet, strict=True):
        assert a["strategy"] == b["strategy"] and float(a["energy_kj"]) == b["energy_kj"]
    assert (tmp_path / "b.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    ("flag", "value", "says"),
    [
        ("--soc0", "0.1:1.5:0.5", "--soc0 must be within 0..1"),
        ("--strategy", "uniform,best", "--strategy must name some of uniform, vnorm, vdclink"),
        ("--controller", "c", "--controller must name some of float, fixed"),
        ("--cycle", "paris", "--cycle must name some of manhattan"),
        ("--battery-r-mohm", "0,10", "--battery-r-mohm must be more than 0 and at most 1000 mOhm"),
        ("--out", "table.xlsx", "--out must end in .csv or .parquet"),
        ("--aux-w", "1:2", "--aux-w must be A,B,... or START:STOP:STEP"),
    ],
)
def test_a_wrong_sweep_flag_is_one_line(flag, value, says, capsys):
    assert main(["sweep", "--duration", DURATION, flag, value, "--quiet"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert says in err and err.count("\n") == 1, err


def test_the_fixed_controllers_table_resolution_is_an_axis_the_float_controller_does_not_have(manhattan):
    grid = _grid(manhattan, soc0=[0.2], controller=["float", "fixed"], tables=["shipped", "coarse-x2"])
    rows = sweep.run(grid, Executor(1))
    assert [(r["controller"], r["tables"]) for r in rows] == [
        ("float", "none"), ("float", "none"),
        ("fixed", "shipped"), ("fixed", "shipped"), ("fixed", "coarse-x2"), ("fixed", "coarse-x2"),
    ]  # fmt: skip
    shipped, coarse = (next(r for r in rows if r["tables"] == t and r["strategy"] == "vdclink")
                       for t in ("shipped", "coarse-x2"))  # fmt: skip
    assert shipped["energy_kj"] != coarse["energy_kj"]  # a coarser table is another controller


def test_a_load_the_pack_cannot_give_at_the_sweeps_worst_corner_is_refused(capsys):
    """15 kW of auxiliary load: fine at 90 % SOC and 10 mOhm, too much at 0 % SOC (73 V) and 500 mOhm, where
    Eq. 25's largest power is 73^2 / (4 x 0.5) = 2.7 kW; the corner is found without visiting every point."""
    argv = ["sweep", "--duration", DURATION, "--soc0", "0.0,0.9", "--aux-w", "0,15000", "--battery-r-mohm",
            "10,500", "--quiet"]  # fmt: skip
    assert main(argv) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "--aux-w 15000 W is more than the pack gives at SOC 0%" in err and err.count("\n") == 1, err


def test_a_flat_benefit_curve_is_drawn_flat_with_plain_tick_labels():
    """A benefit that moves by rounding noise (a one-voltage map's vnorm = vdclink) is not magnified into a
    curve under a '1e-12 + 5.07' offset: the panel spans at least MIN_SPAN_PCT, its labels need no offset."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hil.report.sweep_table import MIN_SPAN_PCT, _readable_axis

    fig, (flat, steep) = plt.subplots(1, 2)
    flat.plot([10, 30, 50], [5.07, 5.07 + 1e-12, 5.07])
    steep.plot([10, 30, 50], [2.0, 9.0, 8.0])
    steep_ylim = steep.get_ylim()
    for ax in (flat, steep):
        _readable_axis(ax)
    fig.canvas.draw()
    low, high = flat.get_ylim()
    assert high - low == pytest.approx(MIN_SPAN_PCT) and low < 5.07 < high
    assert flat.yaxis.get_major_formatter().get_offset() == ""
    assert steep.get_ylim() == steep_ylim  # a curve that moves keeps matplotlib's own limits
    plt.close(fig)
