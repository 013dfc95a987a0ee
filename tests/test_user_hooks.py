"""Hooks for users: the fault injector as a python-can interface, the pytest plugin's hil_bench, the keyword
API and its example script."""

from __future__ import annotations

import json
import subprocess
import sys
import uuid
from pathlib import Path

import can
import pytest

from hil.cli.main import EXIT_OK, main
from hil.faults.interface import INTERFACE
from hil.testing.bench import Bench

ROOT = Path(__file__).resolve().parents[1]


def _pair(**faults):
    channel = f"hooks-{uuid.uuid4().hex[:8]}"
    faulty = can.Bus(interface=INTERFACE, wrapped_interface="virtual", channel=channel, **faults)
    return faulty, can.Bus(interface="virtual", channel=channel)


def _frame(fid: int = 0x110) -> can.Message:
    return can.Message(arbitration_id=fid, data=bytes(range(8)), is_extended_id=False)


def test_the_faulty_interface_is_registered_with_python_can():
    assert INTERFACE in can.VALID_INTERFACES


@pytest.mark.parametrize(
    ("faults", "frames"),
    [
        ({}, 1),  # no fault: a plain wrapper
        ({"fault": "loss", "rate": 1.0}, 0),
        ({"fault": "duplicate"}, 2),
        ({"fault": "loss", "target": "BMS_LIMITS", "rate": 1.0}, 1),  # another message's fault
        ({"fault": "loss", "rate": 1.0, "start_s": 3600.0}, 1),  # not yet
    ],
)
def test_user_code_on_the_faulty_interface_gets_the_faults_it_names(faults, frames):
    faulty, listener = _pair(**faults)
    with faulty, listener:
        faulty.send(_frame())
        got = []
        while (msg := listener.recv(0.05)) is not None:
            got.append(msg)
    assert len(got) == frames and all(bytes(m.data) == bytes(range(8)) for m in got)


def test_a_bit_flip_on_the_faulty_interface_changes_exactly_one_bit():
    faulty, listener = _pair(fault="bit_flip", rate=1.0, seed=3)
    with faulty, listener:
        faulty.send(_frame())
        got = listener.recv(1.0)
    assert sum(bin(a ^ b).count("1") for a, b in zip(got.data, range(8), strict=True)) == 1


def test_python_cans_config_file_opens_the_faulty_bus(tmp_path, monkeypatch):
    channel = f"hooks-{uuid.uuid4().hex[:8]}"
    (tmp_path / ".canrc").write_text(
        f"[default]\ninterface = {INTERFACE}\nwrapped_interface = virtual\nchannel = {channel}\n"
        "fault = loss\nrate = 1\n"
    )
    monkeypatch.setenv("HOME", str(tmp_path))
    monkeypatch.setattr(can, "rc", {})
    with can.Bus() as faulty, can.Bus(interface="virtual", channel=channel) as listener:
        assert isinstance(faulty, can.BusABC) and INTERFACE in faulty.channel_info
        faulty.send(_frame())
        assert listener.recv(0.05) is None


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({}, "give wrapped_interface=NAME"),
        ({"wrapped_interface": "virtual", "fault": "melt"}, "unknown fault 'melt'"),
        ({"wrapped_interface": "virtual", "rate": 0.5}, "rate given without fault=KIND"),
        ({"wrapped_interface": "virtual", "fault": "loss", "duration_s": 0}, "duration_s > 0"),
        ({"wrapped_interface": "virtual", "fault": "loss", "target": "NOPE"}, "unknown target 'NOPE'"),
    ],
)
def test_a_wrong_faulty_bus_configuration_is_one_clear_error(kwargs, needle):
    with pytest.raises(ValueError, match=needle):
        can.Bus(interface=INTERFACE, channel="x", **kwargs)


def _compare(capsys, *bus: str) -> dict:
    argv = ["compare", "--duration", "3", "--strategy", "vdclink", "--json", *bus]
    assert main(argv) == EXIT_OK
    return json.loads(capsys.readouterr().out)


def test_the_hil_on_the_faulty_interface_without_a_fault_is_the_hil_on_the_bus_it_wraps(capsys):
    plain = _compare(capsys)
    wrapped = _compare(capsys, "-i", INTERFACE, "-c", f"hooks-{uuid.uuid4().hex[:8]}",
                       "--bus-kwargs", "wrapped_interface=virtual")  # fmt: skip
    assert wrapped["strategies"]["vdclink"]["energy_kj"] == plain["strategies"]["vdclink"]["energy_kj"]
    fault = ["fault=loss", "target=VCU_TRQ_CMD_FL", "rate=1"]
    lossy = _compare(capsys, "-i", INTERFACE, "-c", f"hooks-{uuid.uuid4().hex[:8]}",
                     "--bus-kwargs", "wrapped_interface=virtual", *fault)  # fmt: skip
    heard = lossy["timing"]["vdclink"]["messages"]
    assert "VCU_TRQ_CMD_FL" not in heard and "VCU_TRQ_CMD_FR" in heard


def test_the_keyword_api_runs_the_bench_with_and_without_faults():
    bench = Bench()
    clean = bench.run(duration_s=40)
    lost = bench.fault("loss_burst", target="DRIVER_DEMAND", start_s=25, duration_s=1)
    faulty = bench.run(duration_s=40, faults=[lost])
    assert clean.result.distance_km > 0.1 and clean.timing["deadline_misses"] == 0
    # without the demand the VCU stops driving (SAFE after 30 ms): the bus falls behind, then catches up
    assert faulty.result.max_speed_error_kmh > 5 * clean.result.max_speed_error_kmh
    assert faulty.result.energy_kj < clean.result.energy_kj


def test_the_pytest_plugin_gives_users_a_bench_fixture_and_its_options(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(ROOT / "examples" / "test_my_vcu.py")],
        capture_output=True, text=True, cwd=tmp_path, check=False, timeout=600,
    )  # fmt: skip
    assert done.returncode == 0 and "2 passed" in done.stdout, done.stdout + done.stderr
    helped = subprocess.run([sys.executable, "-m", "pytest", "--help"], capture_output=True, text=True, cwd=tmp_path)
    assert "--hil-interface" in helped.stdout and "--hil-channel" in helped.stdout


def test_an_interface_python_can_does_not_know_stops_the_plugins_run_at_its_start(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "--hil-interface", "virtul",
         str(ROOT / "examples" / "test_my_vcu.py")], capture_output=True, text=True, cwd=tmp_path, check=False,
        timeout=600,
    )  # fmt: skip
    assert done.returncode == pytest.ExitCode.USAGE_ERROR, done.stdout + done.stderr
    assert "--hil-interface 'virtul' is not a python-can interface" in done.stderr and "passed" not in done.stdout


def test_the_example_script_runs(tmp_path):
    done = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "bench_api.py")], capture_output=True, text=True, cwd=tmp_path,
        check=False, timeout=600,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "fault-free:" in done.stdout and "1 bit flipped" in done.stdout


@pytest.mark.parametrize(("vehicle", "counts"), [({}, 1000), ({"vehicle": "orion-bus"}, 500)])
def test_a_voltage_fault_on_the_faulty_interface_is_in_the_named_vehicles_volts(vehicle, counts):
    from dbc import database
    from firmware_model.wire_layout import BMS_STATUS
    from hil.bench.frames import Transmitter

    faulty, listener = _pair(fault="vdc_high", target="BMS_STATUS", value=10.0, **vehicle)
    sent = Transmitter(BMS_STATUS).frame([0, 0, 0, 0, 15000, 0, 2000])
    with faulty, listener:
        faulty.send(sent)
        got = listener.recv(1.0)
    raw = database().get_message_by_name("BMS_STATUS").decode(bytes(got.data), scaling=False)
    assert raw["Bms_PackVoltage"] == 15000 + counts  # 10 V in 0.01 V (the shuttle's) or 0.02 V (the bus's) steps


def test_an_unknown_vehicle_on_the_faulty_interface_is_one_clear_error():
    with pytest.raises(ValueError, match="nope"):
        can.Bus(interface=INTERFACE, channel="x", wrapped_interface="virtual", vehicle="nope")


def test_an_attack_on_the_faulty_interface_forges_the_demand_the_wrapped_node_sends():
    """The hostile node beside user code: after the plant's DRIVER_DEMAND, a forgery with the next E2E counter,
    once a step however many frames the node sends in it."""
    from firmware_model.wire_codec import CODECS
    from firmware_model.wire_layout import DRIVER_DEMAND
    from hil.bench.frames import Transmitter

    faulty, listener = _pair(fault="forged_demand", target="DRIVER_DEMAND", duration_s=60.0)
    tx = Transmitter(DRIVER_DEMAND)
    with faulty, listener:
        faulty.send(tx.frame([1, 1, 4000, 0]))
        faulty.send(tx.frame([1, 1, 4000, 0]))  # the same step (within 10 ms, most likely): one forgery at most
        got = [m for m in iter(lambda: listener.recv(0.05), None)]
    genuine = [m for m in got if CODECS[DRIVER_DEMAND.frame_id].unpack(bytes(m.data))[4] == 4000]
    forged = [m for m in got if CODECS[DRIVER_DEMAND.frame_id].unpack(bytes(m.data))[4] == 32000]
    assert len(genuine) == 2 and 1 <= len(forged) <= 2
    assert got.index(forged[0]) == 1 and forged[0].data[1] & 0x0F == (genuine[0].data[1] & 0x0F) + 1
