"""Processor in the loop: the ECU as Cortex-M4 firmware in QEMU (mps2-an386), against the Python model of the
node and the host C, frame for frame; its fault reports; its build cache."""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from firmware_model.calib import has_motor
from firmware_model.calibration import CALIBRATION
from firmware_model.config import STRATEGY_NAMES
from firmware_model.secoc_port import FdBus
from firmware_model.tx_map import COMMAND_IDS, STATUS_ID, command_payload, status_payload
from firmware_model.vcu import Vcu
from firmware_model.wire_layout import MESSAGES
from hil.bench.clock import START, TICK_ACK, PeerLostError
from hil.bench.frames import Transmitter
from hil.bench.run import run_in_process
from hil.bench.vcu_node import VcuLogic
from hil.cli.main import main
from hil.ecu.host_c import CVcu
from hil.ecu.pil import OWNER, QEMU_DIR_PREFIX, FirmwareError, PilVcu, remove_stale_dirs
from hil.ecu.target_build import build_firmware
from plant.cache import CacheError
from plant.params import DEFAULT
from tests.test_ecu_c import drive
from tests.vcu_inputs import TEST_KEYS, PlantFrames, frame_steps, lockstep, secured_steps

pytestmark = pytest.mark.skipif(
    shutil.which("qemu-system-arm") is None or shutil.which("arm-none-eabi-gcc") is None,
    reason="needs qemu-system-arm and gcc-arm-none-eabi (apt install qemu-system-arm gcc-arm-none-eabi "
    "libnewlib-arm-none-eabi; .ci/run installs them)",
)


@pytest.fixture(scope="module")
def firmware(tmp_path_factory):
    return build_firmware(CALIBRATION, cache=tmp_path_factory.mktemp("pil_cache"))


def python_answers(outputs: list, motors_per_axle: int = 2) -> list[list[tuple[int, bytes]]]:
    """The frames the Python node (`VcuLogic`: tx_map's payloads, one Transmitter per message) sends for the
    Python model's outputs of each step, after HIL_TICK(START)'s acknowledgement."""
    present = [has_motor(motors_per_axle, w) for w in range(4)]
    commands = [Transmitter(MESSAGES[fid]) for fid in COMMAND_IDS]
    status, ack = Transmitter(MESSAGES[STATUS_ID]), Transmitter(TICK_ACK)
    answers = [[ack.frame([START])]]
    for k, out in enumerate(outputs):
        frames = [tx.frame(command_payload(out, w, present[w])) for w, tx in enumerate(commands)]
        answers.append([*frames, status.frame(status_payload(out)), ack.frame([k])])
    return [[(f.arbitration_id, bytes(f.data)) for f in step] for step in answers]


@pytest.mark.parametrize("strategy", STRATEGY_NAMES)
def test_the_firmware_in_qemu_sends_the_python_models_and_the_host_cs_commands_over_the_whole_manhattan_cycle(
    firmware, vcu_c, manhattan_fixed_runs, strategy
):
    """The inputs of the full offline Manhattan run with the Python model (108,900 steps), as the plant's frames,
    through the firmware in QEMU and the host C: their frames are the Python model's at every step."""
    _, recorders = manhattan_fixed_runs
    plant = PlantFrames()
    steps = [[plant.tick.frame([START])], *(plant.step(k, inp) for k, (inp, _) in enumerate(recorders[strategy].steps))]
    assert len(steps) > 108_000
    expected = python_answers([out for _, out in recorders[strategy].steps])
    index = STRATEGY_NAMES.index(strategy)
    pil = PilVcu(firmware, index).node_logic()
    try:
        got = lockstep(pil, steps)
    finally:
        pil.close()
    assert [k for k, (a, b) in enumerate(zip(got, expected, strict=True)) if a != b] == []
    assert lockstep(CVcu(vcu_c, index).node_logic(), steps) == expected
    assert pil.final["steps"] == len(steps) - 1 and sum(pil.final["rejected"]) == 0


def _driven(pil, steps, python):
    """The PIL logic driven through the steps (then closed: its final counts read), answering as the Python node."""
    try:
        got = drive(pil, steps)
    finally:
        pil.close()
    assert got == drive(python, steps)
    return pil


@pytest.mark.parametrize("strategy", [0, 1, 2])
def test_the_firmware_in_qemu_answers_seeded_wire_traffic_as_the_python_node(firmware, strategy):
    """Flipped bits, wrong lengths, frozen counters, noise, foreign IDs and damaged ticks (tests.vcu_inputs)."""
    steps = frame_steps(strategy + 100, 3000)
    python = VcuLogic(Vcu(CALIBRATION, strategy))
    pil = _driven(PilVcu(firmware, strategy).node_logic(), steps, python)
    assert pil.final["rejected"] == python.mailbox.receiver.rejected
    assert pil.final["accepted"] == python.mailbox.receiver.accepted
    assert pil.final["steps"] == python.steps


@pytest.mark.parametrize("keys", [None, TEST_KEYS], ids=["fd", "secoc"])
def test_the_firmware_in_qemu_answers_seeded_fd_traffic_as_the_python_node(firmware, keys):
    """The same traffic on the CAN FD bus, with SecOC's forgeries, replays and flipped bits (tests.vcu_inputs)."""
    steps = secured_steps(frame_steps(202, 2000), keys, 11)
    python = VcuLogic(Vcu(CALIBRATION, 2), FdBus(keys))
    pil = _driven(PilVcu(firmware, 2).node_logic(FdBus(keys)), steps, python)
    assert pil.final["rejected"] == python.mailbox.receiver.rejected
    assert pil.final["secoc"] == python.fd.verdicts and (keys is None or all(python.fd.verdicts))


def test_hil_energy_with_the_firmware_in_qemu_equals_the_python_models(firmware, manhattan, loss_map, tmp_path):
    segment = manhattan.truncated(60.0)
    for index, strategy in enumerate(STRATEGY_NAMES):
        fixed = run_in_process(segment, strategy, Vcu(CALIBRATION, index), "fixed", DEFAULT, loss_map)
        pil = run_in_process(segment, strategy, PilVcu(firmware, index), "pil", DEFAULT, loss_map)
        assert pil.result.energy_kj == fixed.result.energy_kj
        assert pil.timing["vcu_steps"] == fixed.timing["vcu_steps"] > 5000


def test_a_firmware_hardfault_is_reported_with_its_pc_and_the_log_is_kept(manhattan, loss_map, tmp_path):
    faulty = build_firmware(CALIBRATION, defines=("PIL_TEST_FAULT_AT_STEP=200",), cache=tmp_path / "cache")
    log = tmp_path / "run.log"
    with pytest.raises(FirmwareError, match=r"HardFault at PC 0x[0-9a-f]{8}") as caught:
        run_in_process(manhattan.truncated(10.0), "vdclink", PilVcu(faulty, 2), "pil", DEFAULT, loss_map,
                       log_path=log)  # fmt: skip
    assert isinstance(caught.value, PeerLostError)  # the CLI's exit 3
    pc = int(str(caught.value).split("PC ")[1][:10], 16)
    dump = subprocess.run(
        ["arm-none-eabi-objdump", "-d", f"--start-address={pc:#x}", f"--stop-address={pc + 2:#x}", str(faulty.elf)],
        capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip
    assert f"{pc:x}:" in dump and "udf" in dump  # the PC is the test build's undefined instruction
    assert len(log.read_text().splitlines()) > 200 * 7  # the frames up to the fault


def test_a_firmware_that_stops_answering_is_reported_and_its_qemu_stopped(manhattan, loss_map, tmp_path):
    stuck = build_firmware(CALIBRATION, defines=("PIL_TEST_HANG_AT_STEP=100",), cache=tmp_path / "cache")
    vcu = PilVcu(stuck, 2, timeout_s=1.0)
    with pytest.raises(FirmwareError, match="stopped answering"):
        run_in_process(manhattan.truncated(10.0), "vdclink", vcu, "pil", DEFAULT, loss_map, peer_timeout_s=3.0)
    qemu = vcu.logics[0].qemu
    assert qemu.proc.poll() is not None and not qemu.dir.exists()


def test_a_stale_qemu_directory_is_removed_only_when_its_bench_is_gone(tmp_path):
    gone = subprocess.Popen(["true"])
    gone.wait()
    dead, alive, unowned = (tmp_path / f"{QEMU_DIR_PREFIX}{n}" for n in ("dead", "alive", "unowned"))
    for folder, pid in ((dead, gone.pid), (alive, os.getpid()), (unowned, None)):
        folder.mkdir()
        (folder / "to_ecu").write_bytes(b"")
        if pid is not None:
            (folder / OWNER).write_text(str(pid))
    assert remove_stale_dirs(tmp_path) == [dead]
    assert not dead.exists() and alive.exists() and unowned.exists()


def test_a_sigkilled_pil_node_leaves_no_qemu_and_the_next_run_removes_its_directory():
    """SIGKILL runs no cleanup: the firmware's QEMU ends on its port's end of file; its directory (the FIFOs,
    the console) stays until the next PIL run starts."""
    ecu = subprocess.Popen([sys.executable, "-m", "hil.cli", "ecu", "--controller", "pil", "--peer-timeout", "120"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)  # fmt: skip
    parent = Path("/dev/shm") if os.access("/dev/shm", os.W_OK) else Path(tempfile.gettempdir())
    deadline = time.monotonic() + 600  # the firmware from the cache, built there on a miss
    mine = []
    while not mine:
        assert ecu.poll() is None and time.monotonic() < deadline, ecu.stderr.read() if ecu.poll() else "no QEMU"
        mine = [d for d in parent.glob(f"{QEMU_DIR_PREFIX}*") if (d / OWNER).exists()
                and (d / OWNER).read_text() == str(ecu.pid)]  # fmt: skip
        time.sleep(0.2)
    qemu = [p for p in Path("/proc").glob("[0-9]*") if _cwd(p) == mine[0]]
    assert qemu, "no QEMU runs in the node's directory"
    ecu.kill()
    ecu.wait()
    deadline = time.monotonic() + 30
    while (qemu[0] / "stat").exists() and _state(qemu[0]) != "Z":
        assert time.monotonic() < deadline, "the killed node's QEMU still runs"
        time.sleep(0.1)
    assert mine[0].exists()  # nothing ran to remove it
    assert mine[0] in remove_stale_dirs(parent) and not mine[0].exists()  # what the next QemuEcu does first


def _cwd(proc: Path) -> Path | None:
    try:
        return Path(os.readlink(proc / "cwd"))
    except OSError:
        return None


def _state(proc: Path) -> str:
    try:
        return (proc / "stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return "X"


@pytest.mark.parametrize("damage", ["junk with its checksum", "the elf a directory", "the folder a file"])
def test_a_cached_firmware_that_is_no_firmware_is_rebuilt_and_leaves_no_part_file(tmp_path, damage):
    first = build_firmware(CALIBRATION, cache=tmp_path)
    good, home = first.elf.read_bytes(), first.elf.parent
    if damage == "junk with its checksum":  # arm-none-eabi-size refused it: an internal error
        first.elf.write_bytes(b"junk")
        (home / "ecu.elf.sha256").write_text(hashlib.sha256(b"junk").hexdigest())
    elif damage == "the elf a directory":
        first.elf.unlink()
        first.elf.mkdir()
    else:
        shutil.rmtree(home)
        home.write_text("")
    again = build_firmware(CALIBRATION, cache=tmp_path)
    assert again.elf == first.elf and again.elf.read_bytes() == good and again.flash_bytes == first.flash_bytes
    assert sorted(p.name for p in home.iterdir() if p.name.startswith("ecu.elf")) == ["ecu.elf", "ecu.elf.sha256"]


def test_a_firmware_cache_that_cannot_be_written_is_one_line(tmp_path, monkeypatch):
    (tmp_path / "shuttle-hil").write_text("a file where the cache's folder goes")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    with pytest.raises(CacheError, match=r"cannot write the firmware cache .*: Not a directory"):
        build_firmware(CALIBRATION)


def test_a_corrupt_cached_firmware_is_rebuilt(tmp_path):
    first = build_firmware(CALIBRATION, cache=tmp_path)
    good = first.elf.read_bytes()
    first.elf.write_bytes(good[: len(good) // 2])
    again = build_firmware(CALIBRATION, cache=tmp_path)
    assert again.elf == first.elf and again.elf.read_bytes() == good
    assert (first.elf.parent / "ecu.elf.sha256").read_text() == hashlib.sha256(good).hexdigest()


def test_without_qemu_the_pil_controller_is_a_one_line_error_naming_the_package(tmp_path, capsys, monkeypatch):
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    for name in ("arm-none-eabi-gcc", "arm-none-eabi-size"):
        os.symlink(shutil.which(name), bin_dir / name)
    monkeypatch.setenv("PATH", str(bin_dir))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    assert main(["compare", "--controller", "pil", "--strategy", "vdclink", "--duration", "1", "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "shuttle-hil: error: qemu-system-arm is not installed (apt install qemu-system-arm)"


def test_without_the_cross_compiler_the_pil_controller_is_a_one_line_error(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))
    assert main(["compare", "--controller", "pil", "--strategy", "vdclink", "--duration", "1", "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith("arm-none-eabi-gcc is not installed (apt install gcc-arm-none-eabi libnewlib-arm-none-eabi)")
    assert "\n" not in err
