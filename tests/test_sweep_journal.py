"""`sweep --journal FILE`: each run's row appended as it finishes, and `--resume FILE` runs only the rest; the table
of a resumed sweep is the uninterrupted one's, and a journal of another sweep or other code is refused in one line
(`hil.batch.journal`; the lost scheduler that makes one: tests/test_lost_workers.py)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from hil.cli.main import main

SWEEP = ["sweep", "--soc0", "0.2,0.5", "--duration", "300", "--quiet", "--workers", "1"]


def _lines(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


@pytest.fixture(scope="module")
def whole(tmp_path_factory) -> tuple[Path, Path]:
    """The sweep run uninterrupted: its table and its journal."""
    d = tmp_path_factory.mktemp("whole")
    assert main([*SWEEP, "--journal", str(d / "j.jsonl"), "--out", str(d / "t.csv")]) == 0
    return d / "t.csv", d / "j.jsonl"


def test_the_journal_holds_the_header_and_each_run_once_with_the_rows_of_the_table(whole):
    table, journal = whole
    header, *entries = _lines(journal)
    assert header["journal"] == "sweep" and len(header["batch"]["tasks"]) == 6
    assert set(header["batch"]) == {"vehicles", "cycles", "code", "tasks"}
    assert sorted(e["index"] for e in entries) == list(range(6))
    import csv

    rows = list(csv.DictReader(table.open()))
    for e in entries:
        assert e["label"] == header["batch"]["tasks"][e["index"]]
        assert repr(e["result"]["km_per_kwh"]) == rows[e["index"]]["km_per_kwh"]


def test_a_sweep_resumed_from_a_cut_journal_runs_only_the_rest_and_writes_the_whole_table(whole, tmp_path):
    table, journal = whole
    lines = journal.read_text().splitlines(keepends=True)
    cut = tmp_path / "cut.jsonl"
    cut.write_text("".join(lines[:3]) + lines[3][:40])  # two rows and a torn third
    assert main([*SWEEP, "--resume", str(cut), "--out", str(tmp_path / "t.csv")]) == 0
    assert (tmp_path / "t.csv").read_text() == table.read_text()
    assert sorted(e["index"] for e in _lines(cut)[1:]) == list(range(6))  # 4 run, none twice


def test_a_finished_journal_resumed_runs_nothing_and_writes_the_same_table(whole, tmp_path):
    table, journal = whole
    copy = tmp_path / "j.jsonl"
    copy.write_bytes(journal.read_bytes())
    assert main([*SWEEP, "--resume", str(copy), "--out", str(tmp_path / "t.csv")]) == 0
    assert (tmp_path / "t.csv").read_text() == table.read_text() and copy.read_bytes() == journal.read_bytes()


@pytest.mark.parametrize(
    ("change", "flags", "says"),
    [
        (None, ["--soc0", "0.2,0.6"], "(not this command's tasks)"),
        (None, ["--duration", "200"], "(not this command's cycles)"),
        (None, ["--vehicle", "shuttle-pm25"], "(not this command's tasks, vehicles)"),
        (lambda h: h["batch"].update(code="0.1.0+0000000000000000"), [],
         "(not this command's code: written by 0.1.0+0000000000000000, this is "),
        (lambda h: h.update(journal="faults"), [], "not a sweep journal"),
    ],
    ids=["grid", "cycle", "vehicle", "code", "other_verb"],
)
def test_the_journal_of_another_sweep_or_other_code_is_refused_naming_what_differs(
    whole, tmp_path, capsys, change, flags, says
):
    lines = whole[1].read_text().splitlines(keepends=True)
    header = json.loads(lines[0])
    if change is not None:
        change(header)
    copy = tmp_path / "j.jsonl"
    copy.write_text(json.dumps(header) + "\n" + "".join(lines[1:]))
    code = main([*SWEEP, *flags, "--resume", str(copy), "--out", str(tmp_path / "t.csv")])
    err = capsys.readouterr().err
    assert code == 2 and says in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "t.csv").exists()


def test_journal_with_resume_is_refused_before_any_run(tmp_path, capsys):
    code = main([*SWEEP, "--journal", str(tmp_path / "a.jsonl"), "--resume", str(tmp_path / "b.jsonl")])
    err = capsys.readouterr().err
    assert code == 2 and "give it without --journal" in err and not (tmp_path / "a.jsonl").exists()


def test_a_journal_in_a_missing_directory_is_refused_before_any_run(tmp_path, capsys):
    code = main([*SWEEP, "--journal", str(tmp_path / "no" / "j.jsonl")])
    assert code == 2 and "--journal" in capsys.readouterr().err


def test_a_journal_flag_naming_a_journal_already_there_is_refused_and_leaves_it_whole(whole, tmp_path, capsys):
    """A rerun that forgot --resume would have replaced what the stopped sweep kept."""
    copy = tmp_path / "j.jsonl"
    copy.write_bytes(whole[1].read_bytes())
    assert main([*SWEEP, "--journal", str(copy)]) == 2
    err = capsys.readouterr().err
    assert f"{copy} holds a journal already: --resume {copy} goes on with it" in err, err
    assert copy.read_bytes() == whole[1].read_bytes()


def test_a_resumed_row_without_its_columns_is_a_damaged_journal_in_one_line(whole, tmp_path, capsys):
    lines = whole[1].read_text().splitlines(keepends=True)
    entry = json.loads(lines[2])
    del entry["result"]["energy_kj"]
    copy = tmp_path / "j.jsonl"
    copy.write_text(lines[0] + lines[1] + json.dumps(entry) + "\n")
    assert main([*SWEEP, "--resume", str(copy), "--out", str(tmp_path / "t.csv")]) == 2
    err = capsys.readouterr().err
    assert "j.jsonl:3: a result without its 'energy_kj'" in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "t.csv").exists()


def test_an_output_that_is_a_fifo_is_refused_before_any_run(tmp_path, capsys):
    """Opened for writing, a FIFO with no reader would block the command for ever, after the whole sweep."""
    import os

    fifo = tmp_path / "t.csv"
    os.mkfifo(fifo)
    assert main([*SWEEP, "--out", str(fifo)]) == 2
    assert "not a regular file" in capsys.readouterr().err


@pytest.mark.parametrize("stop", [KeyboardInterrupt, ZeroDivisionError], ids=["ctrl_c", "failed_twice"])
def test_a_sweep_stopped_by_ctrl_c_or_a_failing_run_says_what_it_kept_and_how_to_go_on(
    whole, tmp_path, capsys, monkeypatch, stop
):
    """A lost scheduler's line said how many runs the journal kept and `--resume FILE`; Ctrl-C and a run that
    failed twice said nothing of the journal. Each now says it, and the journal resumes to the whole table."""
    from hil.batch import sweep

    table, _journal = whole
    real, calls = sweep._run, []

    def third_stops(shared, point):
        calls.append(point)
        if len(calls) >= 3:
            raise stop()
        return real(shared, point)

    monkeypatch.setattr(sweep, "_run", third_stops)
    journal = tmp_path / "j.jsonl"
    code = main([*SWEEP, "--journal", str(journal)])
    err = capsys.readouterr().err
    assert code == (130 if stop is KeyboardInterrupt else 1), err
    assert f"2 of 6 runs kept in {journal}: --resume {journal} runs the rest" in err, err
    monkeypatch.setattr(sweep, "_run", real)
    assert main([*SWEEP, "--resume", str(journal), "--out", str(tmp_path / "t.csv")]) == 0
    assert (tmp_path / "t.csv").read_text() == table.read_text()
