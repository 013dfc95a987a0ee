"""The batch executor (`hil.batch.executor`): this process, a local pool, a Dask cluster in this process and a
real `dask scheduler` with two `dask worker` processes; results streamed, a failure retried once, then named;
an interrupted batch leaves no process behind."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hil.batch.executor import DaskExecutor, Executor, Task, TaskFailedError
from hil.batch.local_dask import free_port, local_cluster
from hil.cli.main import EXIT_BAD_INPUT, EXIT_INTERRUPTED, EXIT_PEER_LOST, main

distributed = pytest.importorskip("distributed")
BIN = Path(sys.executable).parent


def scaled(shared: int, x: int) -> int:
    return shared * x


def fails_once(marker_dir: str, name: str) -> str:
    """Fails the first time it runs for `name` (a marker file says it ran), then succeeds."""
    marker = Path(marker_dir) / name
    if not marker.exists():
        marker.touch()
        raise RuntimeError(f"first run of {name}")
    return name


def always_fails(shared: object, x: int) -> int:
    raise ValueError(f"task {x} is broken")


def sleeps(shared: object, seconds: float) -> float:
    time.sleep(seconds)
    return seconds


def interrupted_in_c(shared: object, x: int) -> int:
    """What CPython raises when a signal's handler ran inside a C extension that then returned a result."""
    raise SystemError("CPUDispatcher(<function f>) returned a result with an exception set") from KeyboardInterrupt()


TASKS = [Task(f"x={x}", (x,)) for x in range(7)]


@pytest.fixture(scope="module")
def in_process_cluster():
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address="127.0.0.1:0") as cluster:
        executor = DaskExecutor(cluster.scheduler_address)
        yield executor
        executor.close()


def _executors(in_process_cluster):
    return {"here": Executor(1), "pool": Executor(2), "dask": in_process_cluster}


@pytest.mark.parametrize("where", ["here", "pool", "dask"])
def test_every_task_comes_back_once_with_its_index_whatever_runs_it(where, in_process_cluster):
    got = list(_executors(in_process_cluster)[where].run(scaled, 3, TASKS))
    assert sorted(got) == [(x, 3 * x) for x in range(7)]


@pytest.mark.parametrize("where", ["here", "pool", "dask"])
def test_a_failed_task_is_reported_and_run_once_more(where, in_process_cluster, tmp_path):
    notes = []
    tasks = [Task(f"scenario {name}", (name,)) for name in ("a", "b", "c")]
    executor = _executors(in_process_cluster)[where]
    got = dict(executor.run(fails_once, str(tmp_path), tasks, lambda task, why: notes.append((task.label, why))))
    assert got == {0: "a", 1: "b", 2: "c"}
    assert sorted(notes) == [(f"scenario {n}", f"RuntimeError: first run of {n}") for n in ("a", "b", "c")]


@pytest.mark.parametrize("where", ["here", "pool", "dask"])
def test_a_task_that_fails_twice_stops_the_batch_and_names_itself(where, in_process_cluster):
    with pytest.raises(TaskFailedError, match=r"^x=\d failed twice: ValueError: task \d is broken$"):
        list(_executors(in_process_cluster)[where].run(always_fails, None, TASKS[:3]))


def test_the_dask_clients_log_is_silenced_only_while_an_executor_is_open():
    """A lost scheduler's reconnection lines are the executor's to word (one line); distributed.client logs again
    once every executor is closed, whatever order two open at once close in (each restoring the level it found
    left it silenced for good), and its level is the process's."""
    import logging

    from distributed import LocalCluster

    log = logging.getLogger("distributed.client")
    record = log.makeRecord(log.name, logging.ERROR, __file__, 0, "reconnecting", (), None)

    def emitted() -> bool:
        return log.isEnabledFor(record.levelno) and bool(log.filter(record))

    level, others = log.level, list(log.filters)  # the module's own executor (`in_process_cluster`) may be open
    for other in others:
        log.removeFilter(other)
    try:
        with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address="127.0.0.1:0") as c:
            assert emitted()
            first = DaskExecutor(c.scheduler_address)
            second = DaskExecutor(c.scheduler_address)
            assert not emitted()
            first.close()
            assert not emitted()  # the second still open
            second.close()
            assert emitted() and log.level == level
    finally:
        for other in others:
            log.addFilter(other)


def test_a_pool_batch_stopped_midway_leaves_no_worker_process():
    import multiprocessing

    batch = Executor(2).run(sleeps, None, [Task(f"sleep {i}", (0.2 if i == 0 else 30.0,)) for i in range(4)])
    assert next(batch) == (0, 0.2)
    started = time.monotonic()
    batch.close()  # as an interruption ends the batch: the running 30 s tasks are stopped, not waited for
    assert time.monotonic() - started < 10.0
    assert multiprocessing.active_children() == []


def _session_processes(sid: int) -> list[int]:
    """The processes of a session (a command started with start_new_session and what it started)."""
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[3]) == sid:  # after ")": state, ppid, pgrp, session
                out.append(int(entry.name))
    return out


@pytest.fixture(scope="module")
def dask_cluster():
    """A real `dask scheduler` and two `dask worker` processes on 127.0.0.1, stopped afterwards."""
    with local_cluster(2) as address:
        yield address


def test_the_campaign_on_a_real_scheduler_and_two_workers_equals_the_local_run(dask_cluster, capsys):
    args = ["faults", "--duration", "40", "--seeds", "1", "--faults", "bit_flip,stale,bus_off", "--json"]
    assert main([*args, "--scheduler", dask_cluster]) == 0
    on_cluster = json.loads(capsys.readouterr().out)
    assert main([*args, "--workers", "1"]) == 0
    here = json.loads(capsys.readouterr().out)
    assert on_cluster == here and len(here["results"]) == 3


def test_a_scheduler_that_is_not_an_address_or_not_there_is_one_line(capsys):
    assert main(["faults", "--scheduler", "localhost:8786"]) == EXIT_BAD_INPUT
    assert "--scheduler must be tcp://HOST:PORT" in capsys.readouterr().err
    port = free_port()  # nothing listens there
    code = main(["faults", "--duration", "40", "--seeds", "1", "--scheduler", f"tcp://127.0.0.1:{port}"])
    err = capsys.readouterr().err
    assert code == EXIT_PEER_LOST and err.count("\n") == 1
    assert f"cannot reach the Dask scheduler tcp://127.0.0.1:{port}" in err


def test_an_interrupted_campaign_exits_130_and_leaves_no_process_behind():
    cmd = [BIN / "shuttle-hil", "faults", "--duration", "120", "--seeds", "4", "--workers", "2", "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True, text=True)
    try:
        deadline = time.monotonic() + 120
        while len(_session_processes(proc.pid)) < 3 and time.monotonic() < deadline:  # the CLI and two workers
            time.sleep(0.2)
        assert len(_session_processes(proc.pid)) >= 3, "the pool's workers did not start"
        os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C: the terminal signals the whole process group
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == EXIT_INTERRUPTED, err
    assert err.strip().endswith("interrupted") and "Traceback" not in err
    deadline = time.monotonic() + 5.0  # the pool's resource tracker ends when the last of them has
    while _session_processes(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    left = {pid: Path(f"/proc/{pid}/cmdline").read_bytes()[:100] for pid in _session_processes(proc.pid)}
    assert left == {}


def test_an_interruption_a_c_extension_wrapped_is_passed_on_not_retried():
    notes = []
    with pytest.raises(SystemError) as raised:
        list(Executor(1).run(interrupted_in_c, None, TASKS[:2], on_retry=lambda task, why: notes.append(why)))
    assert isinstance(raised.value.__cause__, KeyboardInterrupt) and notes == []
