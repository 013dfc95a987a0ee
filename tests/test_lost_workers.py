"""Lost Dask workers and a lost scheduler: a worker killed mid-batch has its tasks rerun elsewhere and every
result comes back once, as the local run gives it; a scheduler lost mid-batch is one line, the results so far
are kept in `--out`, and `--resume` runs only the rest."""

from __future__ import annotations

import json
import os
import signal
import threading
import time
from pathlib import Path

import pytest

from hil.batch.local_dask import local_cluster
from hil.cli.main import main

distributed = pytest.importorskip("distributed")
CAMPAIGN = ["faults", "--duration", "40", "--seeds", "2", "--faults", "bit_flip,stale,bus_off", "--json"]


@pytest.fixture(scope="module")
def cluster():
    """A real `dask scheduler` with three `dask worker` processes (each test kills one)."""
    with local_cluster(3) as address:
        yield address


class WorkerKiller(threading.Thread):
    """Kills (SIGKILL) the first worker process seen running a task of the batch."""

    def __init__(self, address: str) -> None:
        super().__init__(daemon=True)
        self.address, self.killed, self.stop = address, [], threading.Event()

    def run(self) -> None:
        from distributed import Client

        with Client(self.address, timeout=30, set_as_default=False) as client:
            while not self.stop.is_set() and not self.killed:
                busy = [w for w, keys in client.processing().items() if keys]
                if busy:
                    pid = client.run(os.getpid, workers=busy[:1])[busy[0]]
                    os.kill(pid, signal.SIGKILL)
                    self.killed.append(pid)
                time.sleep(0.05)


def _with_a_worker_killed(address: str, args: list[str]) -> int:
    killer = WorkerKiller(address)
    killer.start()
    try:
        code = main([*args, "--scheduler", address])
    finally:
        killer.stop.set()
        killer.join(30)
    assert len(killer.killed) == 1, "no worker was seen running a task"
    return code


@pytest.fixture(scope="module")
def whole_campaign(tmp_path_factory) -> tuple[dict, Path]:
    """The campaign run here, uninterrupted: its report and its journal."""
    import contextlib
    import io

    journal = tmp_path_factory.mktemp("journal") / "whole.jsonl"
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main([*CAMPAIGN, "--workers", "1", "--out", str(journal)]) == 0
    return json.loads(out.getvalue()), journal


def test_a_worker_killed_mid_campaign_has_its_scenarios_rerun_and_the_verdicts_are_the_local_ones(
    cluster, whole_campaign, capsys
):
    assert _with_a_worker_killed(cluster, CAMPAIGN) == 0
    on_cluster = json.loads(capsys.readouterr().out)
    assert on_cluster == whole_campaign[0] and len(on_cluster["results"]) == 6  # each once: 3 faults x 2 seeds


def test_a_worker_killed_mid_sweep_has_its_runs_rerun_and_the_table_is_the_local_one(cluster, tmp_path):
    sweep = ["sweep", "--soc0", "0.2:0.9:0.1", "--duration", "600", "--quiet"]
    assert _with_a_worker_killed(cluster, [*sweep, "--out", str(tmp_path / "cluster.csv")]) == 0
    assert main([*sweep, "--workers", "1", "--out", str(tmp_path / "here.csv")]) == 0
    assert (tmp_path / "cluster.csv").read_text() == (tmp_path / "here.csv").read_text()


def _lines(path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def test_a_campaign_resumed_from_a_cut_journal_runs_only_the_rest_and_reports_as_the_whole_run(
    whole_campaign, tmp_path, capsys
):
    report, whole = whole_campaign
    lines = whole.read_text().splitlines(keepends=True)
    assert len(lines) == 1 + 6 and _lines(whole)[0]["journal"] == "faults"
    assert [e["result"] for e in sorted(_lines(whole)[1:], key=lambda e: e["index"])] == report["results"]
    cut = tmp_path / "cut.jsonl"
    cut.write_text("".join(lines[:3]) + lines[3][: len(lines[3]) // 2])  # two verdicts and a torn third
    assert main([*CAMPAIGN, "--workers", "1", "--resume", str(cut)]) == 0
    assert json.loads(capsys.readouterr().out) == report
    entries = _lines(cut)[1:]
    assert len(entries) == 6 and sorted(e["index"] for e in entries) == list(range(6))  # 4 run, none twice


@pytest.mark.parametrize(
    ("make", "flags", "says"),
    [
        (None, ["--resume", "{d}/none.jsonl"], "No such file"),
        (None, ["--resume", "/dev/zero"], "not a regular file"),
        ("", ["--resume", "{d}/j.jsonl"], "empty (no header line)"),
        ('{"journal": "sweep", "batch": {}}\n', ["--resume", "{d}/j.jsonl"], "not a faults journal"),
        ("[1, 2]\n", ["--resume", "{d}/j.jsonl"], "j.jsonl:1: not a JSON object"),
        (None, ["--resume", "{d}/j.jsonl", "--out", "{d}/k.jsonl"], "give it without --out"),
    ],
    ids=["missing", "device", "empty", "other_kind", "not_an_object", "with_out"],
)
def test_a_journal_that_cannot_be_resumed_from_is_one_line_before_any_run(tmp_path, capsys, make, flags, says):
    if make is not None:
        (tmp_path / "j.jsonl").write_text(make)
    code = main([*CAMPAIGN, "--workers", "1", *(f.format(d=tmp_path) for f in flags)])
    err = capsys.readouterr().err
    assert code == 2 and says in err and len(err.strip().splitlines()) == 1, err


def test_the_journal_of_another_campaign_is_refused_naming_what_differs(tmp_path, capsys):
    journal = tmp_path / "j.jsonl"
    short = [a if a != "stale" else "loss" for a in CAMPAIGN]
    assert main([*short, "--workers", "1", "--seeds", "1", "--out", str(journal)]) == 0
    capsys.readouterr()
    assert main([*CAMPAIGN, "--workers", "1", "--resume", str(journal)]) == 2
    assert "another batch's journal (not this command's tasks)" in capsys.readouterr().err


def _with_the_scheduler_killed(args: list[str], journal: Path) -> int:
    """`args` on a one-worker cluster whose scheduler is SIGKILLed once the journal holds one result."""
    from distributed import Client

    with local_cluster(1) as address:
        with Client(address, timeout=30, set_as_default=False) as client:
            scheduler_pid = client.run_on_scheduler(os.getpid)

        def kill_when_one_is_kept() -> None:
            deadline = time.monotonic() + 300
            while time.monotonic() < deadline:
                if journal.exists() and journal.read_text().count("\n") >= 2:  # the header and one result
                    os.kill(scheduler_pid, signal.SIGKILL)
                    return
                time.sleep(0.05)

        killer = threading.Thread(target=kill_when_one_is_kept, daemon=True)
        killer.start()
        code = main([*args, "--scheduler", address])
        killer.join(30)
    return code


def test_a_scheduler_lost_mid_campaign_is_one_line_keeps_the_verdicts_so_far_and_resume_finishes(
    whole_campaign, tmp_path, capsys
):
    journal = tmp_path / "j.jsonl"
    code = _with_the_scheduler_killed([*CAMPAIGN, "--out", str(journal)], journal)
    err = capsys.readouterr().err
    kept = journal.read_text().count("\n") - 1
    assert code == 3 and len(err.strip().splitlines()) == 1, err
    assert "lost the Dask scheduler tcp://" in err and f"{kept} of 6 scenarios kept in {journal}" in err
    assert 1 <= kept < 6
    assert main([*CAMPAIGN, "--workers", "1", "--resume", str(journal)]) == 0
    assert json.loads(capsys.readouterr().out) == whole_campaign[0]


def test_a_scheduler_lost_mid_sweep_is_one_line_keeps_the_rows_so_far_and_resume_writes_the_whole_table(
    tmp_path, capsys
):
    sweep = ["sweep", "--soc0", "0.2:0.5:0.1", "--duration", "300", "--quiet"]
    assert main([*sweep, "--workers", "1", "--out", str(tmp_path / "here.csv")]) == 0
    journal = tmp_path / "j.jsonl"
    code = _with_the_scheduler_killed([*sweep, "--journal", str(journal), "--out", str(tmp_path / "x.csv")], journal)
    err = capsys.readouterr().err
    kept = journal.read_text().count("\n") - 1
    assert code == 3 and len(err.strip().splitlines()) == 1, err
    assert f"{kept} of 12 runs kept in {journal}: --resume {journal} runs the rest" in err
    assert 1 <= kept < 12 and not (tmp_path / "x.csv").exists()
    assert main([*sweep, "--workers", "1", "--resume", str(journal), "--out", str(tmp_path / "resumed.csv")]) == 0
    assert (tmp_path / "resumed.csv").read_text() == (tmp_path / "here.csv").read_text()
    assert sorted(e["index"] for e in _lines(journal)[1:]) == list(range(12))  # each run once
