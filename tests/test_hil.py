"""The CAN HIL on the in-process virtual bus: the same energy as offline, determinism, logs, failures."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time

import can
import pytest

from dbc.scaling import UNIT
from firmware_model.calibration import CALIBRATION
from firmware_model.config import VDCLINK
from firmware_model.vcu import Vcu
from firmware_model.wire_layout import MESSAGES
from hil.bench.clock import PeerLostError
from hil.bench.run import run_in_process
from hil.ecu.fixed_controller import FixedController
from hil.ecu.host_c import CVcu
from plant.params import DEFAULT
from plant.simulate import simulate

SECONDS = 40.0  # past the first start and stop of the cycle


pytestmark = pytest.mark.usefixtures("logs_from_one_epoch")  # every log of this module starts at 1970


@pytest.fixture(scope="module")
def segment(manhattan):
    return manhattan.truncated(SECONDS)


def _run(segment, loss_map, vcu, log=None, **kw):
    return run_in_process(segment, "vdclink", vcu, "fixed", DEFAULT, loss_map, log_path=log, **kw)


def test_hil_battery_energy_equals_the_offline_fixed_point_run(segment, loss_map):
    hil = _run(segment, loss_map, Vcu(CALIBRATION, VDCLINK))
    offline = simulate(
        segment, "vdclink", loss_map=loss_map, controller=FixedController(Vcu(CALIBRATION, VDCLINK), DEFAULT, UNIT)
    )
    assert hil.result.distance_km > 0.1
    assert abs(hil.result.energy_kj / offline.energy_kj - 1.0) < 1e-3


def test_every_message_keeps_its_dbc_cycle_time_under_the_lockstep_clock(segment, loss_map):
    timing = _run(segment, loss_map, Vcu(CALIBRATION, VDCLINK)).timing
    cyclic = {m.name for m in MESSAGES.values() if not m.name.startswith("HIL_")}
    assert cyclic <= set(timing["messages"])
    assert not {"HIL_TICK", "HIL_TICK_ACK"} & set(timing["messages"])  # sent on an event: no cycle time to judge
    for name in cyclic:
        assert timing["messages"][name]["within_tolerance_pct"] == 100.0, name
    assert timing["deadline_misses"] == 0 and sum(timing["frames_rejected"].values()) == 0
    assert timing["frames_sent"] > 0 and timing["latency_ms"]["p99"] is not None


def test_lockstep_run_gives_the_same_log_twice(segment, loss_map, tmp_path):
    logs = [tmp_path / "a.log", tmp_path / "b.log"]
    for log in logs:
        _run(segment, loss_map, Vcu(CALIBRATION, VDCLINK), log)
    assert logs[0].read_bytes() == logs[1].read_bytes()
    assert len(logs[0].read_text().splitlines()) > 1000


def test_c_and_python_controllers_put_the_same_frames_on_the_bus(segment, loss_map, vcu_c, tmp_path):
    py, c = tmp_path / "python.log", tmp_path / "c.log"
    _run(segment, loss_map, Vcu(CALIBRATION, VDCLINK), py)
    _run(segment, loss_map, CVcu(vcu_c, VDCLINK), c)
    assert py.read_bytes() == c.read_bytes()


@pytest.mark.parametrize("suffix", [".log", ".asc", ".blf"])
def test_log_in_each_format_reads_back_with_every_frame(segment, loss_map, tmp_path, suffix):
    log = tmp_path / f"bus{suffix}"
    hil = _run(segment, loss_map, Vcu(CALIBRATION, VDCLINK), log)
    frames = list(can.LogReader(str(log)))
    assert len(frames) == hil.timing["frames_sent"] + hil.timing["frames_received"]


def test_log_decodes_with_cantools_on_our_dbc(segment, loss_map, tmp_path):
    from dbc import dbc_text

    dbc = tmp_path / "shuttle.dbc"
    dbc.write_text(dbc_text())
    log = tmp_path / "bus.log"
    _run(segment.truncated(2.0), loss_map, Vcu(CALIBRATION, VDCLINK), log)
    proc = subprocess.run(
        [sys.executable, "-m", "cantools", "decode", str(dbc)],
        input=log.read_text(),
        capture_output=True,
        text=True,
        check=True,
    )
    assert "DRIVER_DEMAND(" in proc.stdout and "VCU_TRQ_CMD_RR(" in proc.stdout and "HIL_TICK_ACK(" in proc.stdout
    assert "Unknown" not in proc.stdout


class DyingVcu:
    """A VCU that fails on its 50th step."""

    def __init__(self) -> None:
        self.vcu, self.n = Vcu(CALIBRATION, VDCLINK), 0

    def step(self, inp):
        self.n += 1
        if self.n == 50:
            raise RuntimeError("VCU crashed")
        return self.vcu.step(inp)


class SilentVcu(DyingVcu):
    """A VCU that stops answering on its 50th step (hangs)."""

    def step(self, inp):
        self.n += 1
        if self.n >= 50:
            time.sleep(3600)
        return self.vcu.step(inp)


@pytest.mark.parametrize("vcu_thread", [False, True])
def test_a_vcu_node_that_dies_is_reported_instead_of_hanging(segment, loss_map, vcu_thread):
    t0 = time.monotonic()
    with pytest.raises(RuntimeError, match="VCU crashed"):
        _run(segment, loss_map, DyingVcu(), peer_timeout_s=0.5, vcu_thread=vcu_thread)
    assert time.monotonic() - t0 < 10


def test_lockstep_with_the_vcu_in_a_thread_gives_the_same_log(segment, loss_map, tmp_path):
    one, two = tmp_path / "one.log", tmp_path / "two.log"
    _run(segment, loss_map, Vcu(CALIBRATION, VDCLINK), one)
    _run(segment, loss_map, Vcu(CALIBRATION, VDCLINK), two, vcu_thread=True)
    assert one.read_bytes() == two.read_bytes()


def test_a_vcu_node_that_falls_silent_is_reported_instead_of_hanging(segment, loss_map):
    t0 = time.monotonic()
    with pytest.raises(PeerLostError, match="no HIL_TICK_ACK"):
        _run(segment, loss_map, SilentVcu(), peer_timeout_s=0.5, vcu_thread=True)
    assert time.monotonic() - t0 < 10


@pytest.mark.parametrize(
    ("sig", "code", "said", "clock", "suffix"),
    [
        (signal.SIGINT, 130, "interrupted", "lockstep", ".log"),
        (signal.SIGTERM, 143, "terminated", "lockstep", ".log"),
        (signal.SIGTERM, 143, "terminated", "realtime", ".log"),
        (signal.SIGTERM, 143, "terminated", "realtime", ".blf"),
    ],
)
def test_an_interrupted_or_terminated_run_says_so_and_keeps_its_log(tmp_path, sig, code, said, clock, suffix):
    log = tmp_path / f"bus{suffix}"
    script = shutil.which("shuttle-hil") or os.path.join(os.path.dirname(sys.executable), "shuttle-hil")
    proc = subprocess.Popen(
        [script, "compare", "--strategy", "uniform", "--log", str(log), "--clock", clock, "--quiet"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 60
    while (not log.exists() or log.stat().st_size < 20_000) and time.monotonic() < deadline:
        time.sleep(0.2)
    time.sleep(2.0)  # a realtime run then has frames up to about 2 s after its first write
    proc.send_signal(sig)
    try:
        _out, err = proc.communicate(timeout=30)
    finally:
        proc.kill()  # nothing left behind if the assertion below fails
    assert proc.returncode == code, err
    assert err.strip() == f"shuttle-hil: {said}"
    frames = list(can.LogReader(str(log)))  # every frame parses: the file ends on a whole frame
    assert len(frames) > 500
    if clock == "realtime":  # the log was 0.5 s long or less 2 s before the signal: its tail up to it is kept
        assert frames[-1].timestamp - frames[0].timestamp > 1.5
    if suffix == ".log":
        assert log.read_text().endswith("\n")


@pytest.mark.parametrize(("raised", "code", "said"), [(True, 143, "terminated"), (False, 130, "interrupted")])
def test_a_signal_that_a_c_extension_wrapped_as_system_error_is_still_the_signal(monkeypatch, capsys, raised, code,
                                                                                  said):  # fmt: skip
    """bench/sigterm_stress.py found it: SIGTERM's handler run inside numba's dispatcher, which returned anyway;
    CPython then raises SystemError("... returned a result with an exception set") from the handler's exception."""
    from hil.cli import compare
    from hil.cli.main import Terminated, main

    def dispatcher(args):
        raise SystemError("CPUDispatcher(<function _slice_at>) returned a result with an exception set") from (
            Terminated() if raised else KeyboardInterrupt()
        )

    monkeypatch.setattr(compare, "run", dispatcher)
    assert main(["compare", "--quiet"]) == code
    assert capsys.readouterr().err == f"shuttle-hil: {said}\n"


def _lost_sigterm() -> None:
    """SIGTERM's handler run inside a callback that ignores exceptions (llvmlite's, while numba compiles)."""
    from hil.bench import signals

    try:
        signals.terminate()
    except signals.Terminated:
        pass  # "Exception ignored on calling ctypes callback function"


def test_a_sigterm_whose_exception_was_lost_still_ends_the_run_at_the_next_step(segment, loss_map):
    from hil.bench import signals

    steps = []

    def progress() -> None:
        steps.append(1)
        if len(steps) == 100:
            _lost_sigterm()

    try:
        with pytest.raises(signals.Terminated):
            _run(segment, loss_map, Vcu(CALIBRATION, VDCLINK), progress=progress)
    finally:
        signals.reset()
    assert len(steps) == 100  # the plant's check at the next step ended it


def test_an_error_after_a_lost_sigterm_is_reported_as_the_sigterm(monkeypatch, capsys):
    from hil.cli import compare
    from hil.cli.main import main

    def compiles(args):
        _lost_sigterm()
        raise RuntimeError("no compiled object yet for <Library '_draw'>")  # what numba raised next

    monkeypatch.setattr(compare, "run", compiles)
    assert main(["compare", "--quiet"]) == 143
    assert capsys.readouterr().err == "shuttle-hil: terminated\n"


@pytest.mark.parametrize(("suffix", "controller"), [(".log", "fixed"), (".asc", "c")])
def test_replay_reproduces_the_recorded_commands_bit_for_bit(segment, loss_map, tmp_path, capsys, suffix, controller):
    from hil.cli.main import main

    log = tmp_path / f"bus{suffix}"
    _run(segment, loss_map, Vcu(CALIBRATION, VDCLINK), log)
    code = main(["replay", str(log), "--controller", controller])
    out = capsys.readouterr().out
    assert code == 0 and "identical" in out and "strategy 'vdclink'" in out


def test_replay_of_a_tampered_log_reports_the_difference_and_exits_4(segment, loss_map, tmp_path, capsys):
    from hil.cli.main import main

    log = tmp_path / "bus.log"
    _run(segment.truncated(5.0), loss_map, Vcu(CALIBRATION, VDCLINK), log)
    lines = log.read_text().splitlines()
    i = next(k for k, line in enumerate(lines) if " 0A0#" in line and k > 300)  # a torque command, after the start
    frame_id, data = lines[i].split()[2].split("#")
    flipped = f"{int(data[:2], 16) ^ 0x01:02X}{data[2:]}"
    lines[i] = lines[i].replace(f"{frame_id}#{data}", f"{frame_id}#{flipped}")
    log.write_text("\n".join(lines) + "\n")
    code = main(["replay", str(log)])
    out = capsys.readouterr().out
    assert code == 4 and "differ" in out and "recorded 0A0#" in out


def test_replay_of_a_log_without_lockstep_ticks_is_a_one_line_error(tmp_path, capsys):
    from hil.cli.main import main

    log = tmp_path / "empty.log"
    log.write_text("(0.000000) can0 100#0000000000 R\n")
    code = main(["replay", str(log), "--strategy", "uniform"])
    err = capsys.readouterr().err
    assert code == 2 and "no lockstep step" in err and len(err.strip().splitlines()) == 1


def test_realtime_clock_runs_the_nodes_on_wall_clock_periods(manhattan, loss_map):
    """Functional only (the jitter and latency figures are bench/bench_hil.py's): frames flow at 10 ms."""
    hil = _run(manhattan.truncated(2.0), loss_map, Vcu(CALIBRATION, VDCLINK), clock="realtime")
    t = hil.timing
    assert t["clock"] == "realtime" and 150 <= t["vcu_steps"] <= 250
    cmd = t["messages"]["VCU_TRQ_CMD_FL"]
    assert 9.0 < cmd["mean_ms"] < 11.0 and t["latency_ms"]["p50"] is not None


@pytest.mark.parametrize("strategy", ["uniform", "vnorm", "vdclink"])
def test_hil_full_cycle_energy_is_within_a_tenth_of_a_percent_of_the_offline_fixed_point(
    strategy, manhattan, loss_map, manhattan_fixed_runs
):
    from firmware_model.config import STRATEGY_NAMES

    offline, _ = manhattan_fixed_runs
    hil = run_in_process(
        manhattan, strategy, Vcu(CALIBRATION, STRATEGY_NAMES.index(strategy)), "fixed", DEFAULT, loss_map
    )
    assert abs(hil.result.energy_kj / offline[strategy].energy_kj - 1.0) < 1e-3
