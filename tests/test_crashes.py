"""Crashes: what a SIGKILL (no cleanup runs) of a node, `compare`, `faults` or `sweep` leaves behind; a torn log
read up to its last whole frame. (PIL's QEMU after a SIGKILL: tests/test_pil.py.)"""

from __future__ import annotations

import gzip
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from firmware_model.calibration import CALIBRATION
from firmware_model.config import VDCLINK
from firmware_model.vcu import Vcu
from hil.bench.buslog import FLUSH_EVERY_S
from hil.bench.log_read import ReplayError, read_log
from hil.bench.run import run_in_process
from plant.params import DEFAULT
from tests.test_executor import _session_processes
from tests.test_hil_transports import GROUP, _script

BIN = Path(sys.executable).parent
_WALL_CLOCK = {k: v for k, v in os.environ.items() if k != "SOURCE_DATE_EPOCH"}  # real-time stamps: wall time
TORN = (".log", ".asc", ".trc", ".csv", ".log.gz", ".asc.gz", ".blf")


def _frames(frames) -> list[tuple]:
    return [(m.arbitration_id, bytes(m.data), round(m.timestamp, 6), m.is_rx) for m in frames]


@pytest.fixture(scope="module")
def whole_logs(manhattan, loss_map, tmp_path_factory) -> dict[str, Path]:
    """One short lockstep run logged in every format a torn tail is read from."""
    out = {}
    for suffix in TORN:
        path = tmp_path_factory.mktemp("logs") / f"bus{suffix}"
        run_in_process(manhattan.truncated(3.0), "vdclink", Vcu(CALIBRATION, VDCLINK), "fixed", DEFAULT, loss_map,
                       log_path=path)  # fmt: skip
        out[suffix] = path
    return out


@pytest.mark.parametrize("suffix", TORN)
@pytest.mark.parametrize("share", [0.37, 0.81])
def test_a_log_cut_at_any_byte_reads_as_a_prefix_of_the_whole_one_and_says_it_is_torn(
    whole_logs, tmp_path, suffix, share
):
    whole = whole_logs[suffix]
    data = whole.read_bytes()
    cut = tmp_path / whole.name
    cut.write_bytes(data[: int(len(data) * share)])
    full, torn = read_log(whole)
    assert torn is None
    part, torn = read_log(cut)
    assert torn is not None and 0 < len(part) < len(full)
    assert _frames(part) == _frames(full)[: len(part)]  # whole frames only: none cut short, none made up


def test_a_blf_cut_inside_any_object_header_reads_up_to_its_last_whole_frame(whole_logs, tmp_path):
    import struct

    from hil.bench.buslog import BusLog

    blf = tmp_path / "many.blf"  # the lockstep log again, flushed every 500 frames: containers to cut into
    log = BusLog(blf)
    for i, msg in enumerate(read_log(whole_logs[".log"])[0]):
        log.write(msg, msg.timestamp - log.start_s, msg.is_rx)
        if i % 500 == 499:
            log.flush()
    log.close()
    data = blf.read_bytes()
    full, _ = read_log(blf)
    at, cuts = struct.unpack_from("<I", data, 4)[0], []  # the file header's size; objects follow, each "LOBJ"
    while at + 16 <= len(data):
        size = struct.unpack_from("<I", data, at + 8)[0]
        cuts += [at + 8, at + 16 + 8]  # inside the object's base header, and inside what follows it
        at += size + size % 4
    assert len(cuts) >= 6  # a few containers
    for i, cut in enumerate(cuts[2:]):  # cut inside the first object there is no whole frame yet: an error
        part_path = tmp_path / f"cut{i}.blf"
        part_path.write_bytes(data[:cut])
        part, torn = read_log(part_path)
        assert torn is not None and _frames(part) == _frames(full)[: len(part)]


def test_a_log_damaged_in_the_middle_is_still_an_error(whole_logs, tmp_path):
    text = gzip.decompress(whole_logs[".log.gz"].read_bytes()).decode()
    lines = text.splitlines(keepends=True)
    lines[40] = "(12.5) can0 ZZZ#00\n"
    bad = tmp_path / "bad.log"
    bad.write_text("".join(lines))
    with pytest.raises(ReplayError, match=r"bad\.log:41: not a candump log line"):
        read_log(bad)


def _started(cmd: list[str], ready, env: dict[str, str] | None = None) -> subprocess.Popen:
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True, text=True,
                            env=env)  # fmt: skip
    deadline = time.monotonic() + 120
    while not ready(proc) and time.monotonic() < deadline:
        if proc.poll() is not None:
            pytest.fail(f"{cmd[1]} ended before the kill: {proc.communicate()[1]}")
        time.sleep(0.1)
    assert ready(proc), f"{cmd[1]} did not get going"
    return proc


def _killed(proc: subprocess.Popen) -> dict[int, bytes]:
    """SIGKILL to the command alone (not its group): what of its session is left 5 s later."""
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=30)
    deadline = time.monotonic() + 5.0
    while _session_processes(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    left = {}
    for pid in _session_processes(proc.pid):
        try:
            left[pid] = Path(f"/proc/{pid}/cmdline").read_bytes()[:100]
        except OSError:
            pass
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    return left


@pytest.mark.parametrize("suffix", [".log.gz", ".blf"])
def test_a_killed_lockstep_compare_leaves_a_log_that_replays_identically_up_to_its_torn_tail(
    tmp_path, suffix, capsys
):
    from hil.cli.main import main

    log = tmp_path / f"bus{suffix}"
    cmd = [BIN / "shuttle-hil", "compare", "--strategy", "uniform", "--log", str(log), "--quiet"]
    proc = _started(cmd, lambda p: log.exists() and log.stat().st_size > 200_000)
    assert _killed(proc) == {}
    assert main(["replay", str(log), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["identical"] and doc["cut"] and doc["frames_compared"] > 1000
    assert doc["torn"] or suffix == ".blf"  # a gzip stream is unfinished; a BLF is whole at its last flush


@pytest.mark.parametrize("suffix", [".log", ".log.gz", ".blf"])
def test_a_killed_real_time_run_loses_at_most_a_few_flush_periods_of_its_log(tmp_path, suffix):
    """The flush policy's bound with room for this host's scheduler (bench/crash_loss.py measures it)."""
    log = tmp_path / f"bus{suffix}"
    cmd = [BIN / "shuttle-hil", "compare", "--strategy", "uniform", "--clock", "realtime", "--log", str(log),
           "--quiet"]  # fmt: skip
    proc = _started(cmd, lambda p: log.exists() and log.stat().st_size > 0, _WALL_CLOCK)
    time.sleep(3.0)
    killed_at = time.time()
    assert _killed(proc) == {}
    frames, _torn = read_log(log)
    lost_s = killed_at - frames[-1].timestamp  # the log's time stamps are wall-clock time in real time
    assert 0.0 <= lost_s < 10 * FLUSH_EVERY_S


@pytest.mark.parametrize(
    "verb",
    [["faults", "--duration", "120", "--seeds", "4"], ["sweep", "--soc0", "0.2:0.9:0.1", "--duration", "300"]],
    ids=["faults", "sweep"],
)
def test_a_killed_batch_leaves_no_worker_behind(verb):
    cmd = [BIN / "shuttle-hil", *verb, "--workers", "2", "--quiet"]
    proc = _started(cmd, lambda p: len(_session_processes(p.pid)) >= 3)  # the command and two workers
    assert _killed(proc) == {}


def _node(netns, verb: str, *args: str) -> subprocess.Popen:
    name, port = netns
    env = {**os.environ, "CAN_CONFIG": json.dumps({"port": port})}
    return subprocess.Popen(
        ["ip", "netns", "exec", name, _script(), verb, "--interface", "udp_multicast", "--channel", GROUP,
         "--peer-timeout", "5", *args],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip


@pytest.mark.parametrize(("killed", "survivor", "said"), [
    ("ecu", "plant", "plant node: no HIL_TICK_ACK for step "),
    ("plant", "ecu", "VCU node: no frame from the plant for 5.0 s"),
])  # fmt: skip
def test_the_node_left_when_the_other_is_killed_exits_3_within_its_timeout(netns, tmp_path, killed, survivor, said):
    log = tmp_path / "plant.log"
    nodes = {"ecu": _node(netns, "ecu", "--quiet"), "plant": _node(netns, "plant", "--duration", "120", "--quiet",
                                                                    "--log", str(log))}  # fmt: skip
    try:
        deadline = time.monotonic() + 60
        while (not log.exists() or log.stat().st_size < 50_000) and time.monotonic() < deadline:
            time.sleep(0.1)
        nodes[killed].kill()  # `ip netns exec` execs the node: this is its process
        killed_at = time.monotonic()
        code = nodes[survivor].wait(timeout=60)
        waited_s = time.monotonic() - killed_at
        err = nodes[survivor].communicate()[1]
    finally:
        for p in nodes.values():
            p.kill()
    assert code == 3 and said in err and len(err.strip().splitlines()) == 1, err
    assert waited_s < 5.0 + 25.0  # its 5 s timeout (long enough for the other's start on a loaded machine), no hang
