"""The HIL across processes: udp_multicast in a network namespace (kernel SocketCAN: tests/test_socketcan.py)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import pytest

from firmware_model.calibration import CALIBRATION
from firmware_model.config import VDCLINK
from firmware_model.vcu import Vcu
from hil.bench.run import run_in_process
from plant.params import DEFAULT

SECONDS = "20"
GROUP = "239.255.42.1"


def _script() -> str:
    return shutil.which("shuttle-hil") or os.path.join(os.path.dirname(sys.executable), "shuttle-hil")


def _two_processes(prefix: list[str], bus: list[str], env: dict[str, str]) -> dict:
    ecu = subprocess.Popen(
        [*prefix, _script(), "ecu", *bus, "--strategy", "vdclink", "--quiet"],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        plant = subprocess.run(
            [*prefix, _script(), "plant", *bus, "--duration", SECONDS, "--json", "--peer-timeout", "10"],
            env=env,
            capture_output=True,
            text=True,
            timeout=120,
        )
        _out, ecu_err = ecu.communicate(timeout=30)
    finally:
        ecu.kill()
    assert plant.returncode == 0, plant.stderr
    assert ecu.returncode == 0, ecu_err
    return json.loads(plant.stdout)


def _in_process_energy_kj(manhattan, loss_map) -> float:
    run = run_in_process(
        manhattan.truncated(float(SECONDS)), "vdclink", Vcu(CALIBRATION, VDCLINK), "fixed", DEFAULT, loss_map
    )
    return run.result.energy_kj


def test_plant_and_ecu_processes_over_udp_multicast_match_the_in_process_run(netns, manhattan, loss_map):
    name, port = netns
    env = {**os.environ, "CAN_CONFIG": json.dumps({"port": port})}
    doc = _two_processes(["ip", "netns", "exec", name], ["--interface", "udp_multicast", "--channel", GROUP], env)
    assert doc["timing"]["interface"] == "udp_multicast"
    assert doc["timing"]["deadline_misses"] == 0 and not doc["timing"]["frames_rejected"]
    assert doc["strategies"]["vdclink"]["energy_kj"] == pytest.approx(
        _in_process_energy_kj(manhattan, loss_map), rel=1e-9
    )


def test_an_ecu_without_a_plant_reports_it_and_exits_3(netns):
    name, port = netns
    env = {**os.environ, "CAN_CONFIG": json.dumps({"port": port})}
    proc = subprocess.run(
        ["ip", "netns", "exec", name, _script(), "ecu", "--interface", "udp_multicast", "--channel", GROUP,
         "--peer-timeout", "1"],
        env=env, capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert proc.returncode == 3
    assert "no frame from the plant" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_an_unknown_interface_is_a_one_line_error(capsys):
    from hil.cli.main import main

    code = main(["compare", "--interface", "nonesuch", "--duration", "1"])
    err = capsys.readouterr().err
    assert code == 2 and "invalid choice: 'nonesuch'" in err and len(err.strip().splitlines()) == 1


def test_an_interface_that_cannot_be_opened_is_a_one_line_error(capsys):
    from hil.cli.main import main

    code = main(["compare", "-i", "socketcan", "-c", "no-such-can9", "--duration", "1"])
    err = capsys.readouterr().err
    assert code == 2 and "cannot open the CAN bus (socketcan channel no-such-can9)" in err, err
    assert len(err.strip().splitlines()) == 1


def test_a_plant_without_an_ecu_reports_it_and_exits_3(netns):
    name, port = netns
    env = {**os.environ, "CAN_CONFIG": json.dumps({"port": port})}
    proc = subprocess.run(
        ["ip", "netns", "exec", name, _script(), "plant", "--interface", "udp_multicast", "--channel", GROUP,
         "--peer-timeout", "1", "--duration", "5", "--quiet"],
        env=env, capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert proc.returncode == 3
    assert "no VCU answered" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
