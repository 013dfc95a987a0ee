"""The bench on kernel SocketCAN (vcan0), with can-utils on the wire.

These run where the kernel has CAN: on this machine inside the guest,
`shuttle-hil vcan-guest -- python -m pytest -m socketcan tests/test_socketcan.py`
(`.ci/run` does it).  There a missing vcan0 or can-utils fails the test instead of
skipping it.  Timeouts are sized for the emulated guest, where Python runs some
30 times slower than on the host and a process takes about 25 s to start.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import can
import pytest

from dbc import database
from firmware_model import e2e
from firmware_model.calibration import CALIBRATION
from firmware_model.config import VDCLINK
from firmware_model.vcu import Vcu
from hil.bench.bus_config import BusConfig
from hil.bench.clock import END, START, TICK, TICK_ACK
from hil.bench.frames import Transmitter, accept_only
from hil.bench.run import run_in_process
from hil.bench.vcu_node import PLANT_IDS
from plant.params import DEFAULT

pytestmark = pytest.mark.socketcan

SECONDS = 10.0  # of the cycle: 1000 lockstep steps, about 10 s on vcan0 in the guest
PROCESS_TIMEOUT_S = 600
CHANNEL = "vcan0"
BUS = ["--interface", "socketcan", "--channel", CHANNEL]
VCU_OUTPUT_IDS = {0x0A0, 0x0A1, 0x0A2, 0x0A3, 0x130}  # the four torque commands and VCU_STATUS


def _script() -> str:
    return os.path.join(os.path.dirname(sys.executable), "shuttle-hil")


def _frames(path: Path) -> list[can.Message]:
    return list(can.LogReader(str(path)))


def _key(msg: can.Message) -> tuple[int, bytes]:
    return msg.arbitration_id, bytes(msg.data)


def _is_start_handshake(msg: can.Message) -> bool:
    """HIL_TICK(START) or its answer, decoded by cantools (the bench neither logs nor counts them)."""
    if msg.arbitration_id not in (TICK.frame_id, TICK_ACK.frame_id):
        return False
    decoded = database().decode_message(msg.arbitration_id, bytes(msg.data), decode_choices=False)  # START's VAL_
    return decoded.get("Hil_Tick", decoded.get("HilAck_Tick")) == START


class _Candump:
    """`candump -L vcan0` into a file while the block runs."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def __enter__(self) -> _Candump:
        self._file = self.path.open("w")
        # an 8 MB socket buffer (-r, root): the emulated guest may schedule candump late while a run floods vcan0
        self._proc = subprocess.Popen(["candump", "-L", "-r", str(8 << 20), CHANNEL], stdout=self._file,
                                      stderr=subprocess.PIPE)
        time.sleep(1.0)  # candump binds its socket
        return self

    def __exit__(self, *exc) -> None:
        time.sleep(0.5)
        self._proc.send_signal(signal.SIGINT)
        self._proc.wait(30)
        self._file.close()


def _two_processes(plant_args: list[str], both: list[str] = (), seconds: float = SECONDS
                   ) -> tuple[subprocess.Popen, subprocess.Popen]:  # fmt: skip
    """`shuttle-hil ecu BOTH` and `shuttle-hil plant BOTH PLANT_ARGS` over vcan0, started in that order."""
    ecu = subprocess.Popen(
        [_script(), "ecu", *BUS, *both, "--strategy", "vdclink", "--peer-timeout", "120"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    plant = subprocess.Popen(
        [_script(), "plant", *BUS, *both, "--duration", str(seconds), "--json", "--quiet", *plant_args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    return ecu, plant


def _finished(ecu: subprocess.Popen, plant: subprocess.Popen) -> str:
    """The plant's output once both processes ended well (both killed whatever happens)."""
    try:
        out, err = plant.communicate(timeout=PROCESS_TIMEOUT_S)
        _, ecu_err = ecu.communicate(timeout=120)
    finally:
        ecu.kill()
        plant.kill()
    assert plant.returncode == 0, err
    assert ecu.returncode == 0, ecu_err
    return out


@pytest.fixture(scope="module")
def live_run(vcan0, can_utils, tmp_path_factory, manhattan, loss_map):
    """Plant and ECU as two processes over vcan0, recorded by candump, and the same run in one process on the
    virtual bus: (plant's JSON, plant's log, candump's log, reference energy, reference log)."""
    tmp = tmp_path_factory.mktemp("vcan")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("SOURCE_DATE_EPOCH", "0")  # both logs (plant process, in-process reference) start at 1970
        with _Candump(tmp / "candump.log"):
            out = _finished(*_two_processes(["--log", str(tmp / "plant.log"), "--peer-timeout", "120"]))
        reference = run_in_process(
            manhattan.truncated(SECONDS), "vdclink", Vcu(CALIBRATION, VDCLINK), "fixed", DEFAULT, loss_map,
            log_path=tmp / "reference.log",
        )  # fmt: skip
    return json.loads(out), tmp / "plant.log", tmp / "candump.log", reference.result.energy_kj, tmp / "reference.log"


def test_plant_and_ecu_processes_over_vcan0_equal_the_in_process_run_frame_for_frame(live_run):
    doc, plant_log, _candump, reference_kj, reference_log = live_run
    assert doc["timing"]["interface"] == "socketcan"
    assert doc["strategies"]["vdclink"]["energy_kj"] == reference_kj
    over_vcan, in_process = _frames(plant_log), _frames(reference_log)
    assert len(over_vcan) == len(in_process) > 12 * 1000
    for i, (a, b) in enumerate(zip(over_vcan, in_process, strict=True)):
        assert (a.timestamp, *_key(a), a.is_rx) == (b.timestamp, *_key(b), b.is_rx), f"frame {i}"


def test_candump_of_a_live_run_holds_the_bench_frames_and_decodes_with_cantools(live_run):
    _doc, plant_log, candump_log, _kj, _ref = live_run
    dumped = [m for m in _frames(candump_log) if not _is_start_handshake(m)]
    assert [_key(m) for m in dumped] == [_key(m) for m in _frames(plant_log)]
    decoded = subprocess.run(
        [os.path.join(os.path.dirname(sys.executable), "cantools"), "decode", "dbc/shuttle.dbc"],
        stdin=candump_log.open(), capture_output=True, text=True, timeout=PROCESS_TIMEOUT_S,
    )  # fmt: skip
    assert decoded.returncode == 0, decoded.stderr
    lines = decoded.stdout.splitlines()
    assert sum(line.startswith("(") for line in lines) == len(_frames(candump_log))  # a heading per frame
    assert not [line for line in lines if "Unknown frame id" in line]
    names = [line[:-1] for line in lines if line.endswith("(") and not line.startswith(" ")]
    assert names.count("VCU_TRQ_CMD_FL") == 1000 and names.count("HIL_TICK") == 1000 + 2  # with START and END


def test_replay_of_the_candump_log_reproduces_the_vcu_commands_bit_for_bit(live_run):
    _doc, _plant_log, candump_log, _kj, _ref = live_run
    done = subprocess.run(
        [_script(), "replay", str(candump_log), "--json"], capture_output=True, text=True, timeout=PROCESS_TIMEOUT_S
    )
    assert done.returncode == 0, done.stdout + done.stderr
    report = json.loads(done.stdout)
    assert report["identical"] and report["steps"] == 1000 and report["frames_compared"] == 5000


def _ecu_listening() -> bool:
    """The ECU's socket holds its kernel filters on vcan0 (HIL_TICK among them): it hears from now on."""
    try:
        table = Path("/proc/net/can/rcvlist_fil").read_text().lower()
    except OSError:
        return False
    rows = [line.split() for line in table.splitlines()]
    return any(row[:1] == [CHANNEL] and int(row[1], 16) == TICK.frame_id for row in rows if len(row) > 2)


def _handshake_with(bus: can.BusABC, timeout_s: float, counter: int) -> None:
    """HIL_TICK(START) with this alive counter (the one before the first played tick's, so that the ECU's
    receiver sees one unbroken sequence) until the ECU answers, as the plant node does."""
    give_up = time.monotonic() + timeout_s
    while not _ecu_listening():
        assert time.monotonic() < give_up, f"the ECU set no kernel filter on {CHANNEL} within {timeout_s} s"
        time.sleep(0.2)
    tx = Transmitter(TICK)
    while time.monotonic() < give_up:
        tx.counter = counter  # the same frame again: a receiver that missed it takes it as the first
        bus.send(tx.frame([START]))
        answer_by = time.monotonic() + 2.0
        while (msg := bus.recv(max(answer_by - time.monotonic(), 0.0))) is not None:
            if msg.arbitration_id == TICK_ACK.frame_id and _is_start_handshake(msg):
                return
    raise AssertionError(f"no ECU answered HIL_TICK(START) within {timeout_s} s")


def _first_steps(frames: list[can.Message], steps: int) -> list[can.Message]:
    """The plant's frames of the first `steps` steps, then HIL_TICK(END) with the counter that follows."""
    plant = [m for m in frames if m.arbitration_id in PLANT_IDS]
    ticks = [i for i, m in enumerate(plant) if m.arbitration_id == TICK.frame_id]
    last = plant[ticks[steps - 1]]
    end = Transmitter(TICK)
    end.counter = e2e.NEXT_COUNTER[database().decode_message(TICK.frame_id, bytes(last.data))["Hil_Counter"]]
    return [*plant[: ticks[steps - 1] + 1], end.frame([END], last.timestamp + 0.01)]


def test_canplayer_plays_a_recorded_log_into_a_live_ecu_which_answers_as_recorded(live_run, tmp_path):
    _doc, plant_log, _candump, _kj, _ref = live_run
    recorded = _frames(plant_log)
    steps, slower = 300, 4  # played at 40 ms a step: the emulated guest's ECU keeps up with real time
    frames = _first_steps(recorded, steps)
    played = tmp_path / "plant-only.log"  # canplayer's input, in candump's log format
    played.write_text(
        "".join(f"({1.0 + m.timestamp * slower:.6f}) {CHANNEL} {m.arbitration_id:03X}#{bytes(m.data).hex().upper()}\n"
                for m in frames)
    )  # fmt: skip
    first_tick = next(m for m in frames if m.arbitration_id == TICK.frame_id)
    ecu = subprocess.Popen(
        [_script(), "ecu", *BUS, "--strategy", "vdclink", "--peer-timeout", "120", "--quiet"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        with can.Bus(interface="socketcan", channel=CHANNEL) as bus:
            first = database().decode_message(TICK.frame_id, bytes(first_tick.data))["Hil_Counter"]
            _handshake_with(bus, 300, (first - 1) % e2e.COUNTER_MODULO)
        with _Candump(tmp_path / "answers.log"):
            subprocess.run(["canplayer", "-I", str(played)], check=True, timeout=PROCESS_TIMEOUT_S)
            _, err = ecu.communicate(timeout=120)  # HIL_TICK(END) ends it
    finally:
        ecu.kill()
    assert ecu.returncode == 0, err
    answers = [_key(m) for m in _frames(tmp_path / "answers.log") if m.arbitration_id in VCU_OUTPUT_IDS]
    assert answers == [_key(m) for m in recorded if m.arbitration_id in VCU_OUTPUT_IDS][: 5 * steps]


def _kernel_filters(sock: socket.socket) -> list[tuple[int, int]]:
    """The CAN_RAW_FILTER list the kernel holds for this socket: (can_id, can_mask) pairs."""
    raw = sock.getsockopt(socket.SOL_CAN_RAW, socket.CAN_RAW_FILTER, 8 * 64)
    return [struct.unpack_from("=II", raw, i) for i in range(0, len(raw), 8)]


def test_the_nodes_acceptance_list_is_a_kernel_filter_on_vcan0(vcan0):
    with can.Bus(interface="socketcan", channel=CHANNEL) as bus:
        accept_only(bus, PLANT_IDS)
        held = _kernel_filters(bus.socket)
    eff = socket.CAN_EFF_FLAG
    assert sorted(held) == sorted((fid, 0x7FF | eff) for fid in PLANT_IDS)  # 11-bit only: extended IDs never match


def _rx_packets() -> int:
    return int(Path(f"/sys/class/net/{CHANNEL}/statistics/rx_packets").read_text())


def test_foreign_traffic_on_vcan0_never_reaches_the_nodes_and_changes_nothing(live_run, manhattan, loss_map):
    _doc, _log, _candump, reference_kj, _ref = live_run
    floods = [
        subprocess.Popen(["cangen", CHANNEL, "-e", "-I", "r", "-g", "1"]),  # random 29-bit IDs
        subprocess.Popen(["cangen", CHANNEL, "-I", "555", "-L", "8", "-g", "1"]),  # an 11-bit ID of nobody's
    ]
    before = _rx_packets()
    try:
        run = run_in_process(
            manhattan.truncated(SECONDS), "vdclink", Vcu(CALIBRATION, VDCLINK), "fixed", DEFAULT, loss_map,
            bus=BusConfig("socketcan", CHANNEL),
        )  # fmt: skip
    finally:
        for flood in floods:
            flood.kill()
            flood.wait()
    flooded = _rx_packets() - before - run.timing["frames_sent"] - run.timing["frames_received"]
    assert flooded > 1000, "cangen put no traffic on vcan0"
    assert run.timing["frames_foreign"] == 0 and run.timing["vcu_frames_foreign"] == 0
    assert not run.timing["frames_rejected"]
    assert run.result.energy_kj == reference_kj


def test_a_killed_ecu_process_ends_the_plant_with_exit_3_and_its_log_replays(vcan0, tmp_path):
    log = tmp_path / "cut.log"
    ecu, plant = _two_processes(["--log", str(log), "--peer-timeout", "5"])
    try:
        give_up = time.monotonic() + PROCESS_TIMEOUT_S
        while (not log.exists() or log.stat().st_size < 200_000) and time.monotonic() < give_up:
            assert plant.poll() is None, plant.stderr.read()
            time.sleep(0.5)
        ecu.kill()
        _, err = plant.communicate(timeout=PROCESS_TIMEOUT_S)
    finally:
        ecu.kill()
        plant.kill()
    assert plant.returncode == 3, err
    assert len(err.strip().splitlines()) == 1 and "no HIL_TICK_ACK for step" in err
    done = subprocess.run(
        [_script(), "replay", str(log), "--json"], capture_output=True, text=True, timeout=PROCESS_TIMEOUT_S
    )
    assert done.returncode == 0, done.stdout + done.stderr
    report = json.loads(done.stdout)
    assert report["identical"] and report["frames_compared"] > 1000
    assert report["unanswered"] <= 1  # 0 when the ECU died after its commands but before HIL_TICK_ACK


def test_the_realtime_clock_runs_over_vcan0_and_reports_its_timing(vcan0):
    done = subprocess.run(
        [_script(), "compare", *BUS, "--clock", "realtime", "--duration", "3", "--strategy", "vdclink", "--quiet"],
        capture_output=True, text=True, timeout=PROCESS_TIMEOUT_S,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "clock realtime" in done.stdout and "frames sent" in done.stdout and "latency p50" in done.stdout
    if os.environ.get("SHUTTLE_HIL_GUEST"):
        assert "timing is not judged" in done.stderr


@pytest.mark.usefixtures("logs_from_one_epoch")
def test_the_fd_bus_with_secoc_over_vcan0_equals_the_in_process_run_frame_for_frame(vcan0, tmp_path, manhattan,
                                                                                      loss_map):
    """Plant and ECU as two processes on vcan0 as a CAN FD bus (the kernel's CANFD_MTU), SecOC on: the same frames,
    FD with the bit-rate switch, as the in-process run on the virtual bus."""
    from firmware_model.secoc_port import SECURED_IDS
    from hil.bench.bus_config import BusConfig
    from hil.bench.secoc_keys import load_keys, new_key_file

    keys = tmp_path / "keys.toml"
    new_key_file(keys)
    out = _finished(*_two_processes(["--log", str(tmp_path / "plant.log"), "--peer-timeout", "120"],
                                    ["--fd", "--secoc", str(keys)], seconds=2.0))  # fmt: skip
    reference = run_in_process(manhattan.truncated(2.0), "vdclink", Vcu(CALIBRATION, VDCLINK), "fixed", DEFAULT,
                               loss_map, bus=BusConfig(fd=True), secoc_keys=load_keys(keys),
                               log_path=tmp_path / "reference.log")  # fmt: skip
    assert json.loads(out)["strategies"]["vdclink"]["energy_kj"] == reference.result.energy_kj
    over_vcan, in_process = _frames(tmp_path / "plant.log"), _frames(tmp_path / "reference.log")
    assert len(over_vcan) == len(in_process) > 12 * 200
    for a, b in zip(over_vcan, in_process, strict=True):
        assert (*_key(a), a.is_fd, a.bitrate_switch) == (*_key(b), b.is_fd, b.bitrate_switch)
        assert a.is_fd == (a.arbitration_id in SECURED_IDS)
