"""`shuttle-hil diag` against the host C ECU on a virtual bus (one process), and the description file it reads:
generated from the same source as the server's tables, it agrees with the tester these tests write from the
docs, and a broken one is refused in one line."""

from __future__ import annotations

import json

import pytest

from firmware_model.calibration import CALIBRATION
from hil.cli.main import EXIT_BAD_INPUT, EXIT_OK, EXIT_PEER_LOST, main
from hil.ecu import diag_description
from tests.ecu_node import Ecu
from tests.uds_tester import DIDS, FUNCTIONAL, REQUEST, RESPONSE, SECRET, SNAPSHOT_DIDS


@pytest.fixture
def ecu(vcu_c, request, tmp_path):
    channel = f"diag-cli-{request.node.name}"
    e = Ecu(vcu_c, channel, nv_file=tmp_path / "dtc.nv")
    e.run()
    yield e, ["--interface", "virtual", "--channel", channel]
    e.close()


def _json(capsys, *argv: str):
    assert main([*argv, "--json"]) == EXIT_OK
    return json.loads(capsys.readouterr().out)


def test_the_description_agrees_with_the_documented_tester():
    doc = diag_description.description(CALIBRATION)
    a = doc["addressing"]
    assert (a["functional_id"], a["request_id"], a["response_id"]) == (FUNCTIONAL, REQUEST, RESPONSE)
    assert int(doc["security"]["secret"], 16) == SECRET
    assert {d["did"]: d["bytes"] for d in doc["dids"]} == {k: len(v) for k, v in DIDS.items()}
    assert doc["snapshot"]["dids"] == list(SNAPSHOT_DIDS)
    speeds = next(d for d in doc["dids"] if d["name"] == "wheel_speeds")
    assert (speeds["scale"], speeds["unit"]) == (0.25, "rpm")  # Inv_MotorSpeed's, from the DBC


def test_read_dtc_lists_the_lost_nodes_with_status_bits_and_freeze_frame(ecu, capsys):
    e, bus = ecu
    e.pause()
    e.step(3)
    rows = _json(capsys, "diag", *bus, "--read-dtc", "--mask", "0x08")
    assert [r["dtc"] for r in rows][:3] == ["U1100-00", "U0111-00", "U0111-87"]
    first = rows[0]
    assert first["status"] == 0x2F and "confirmedDTC" in first["bits"] and "testFailed" in first["bits"]
    assert first["snapshot"]["cycle_time"] == 0.0 and first["snapshot"]["vcu_mode"] == 2
    assert first["extended"] == {"occurrence_counter": 1, "aging_counter": 0}
    assert main(["diag", *bus, "--read-dtc"]) == EXIT_OK
    assert "U1100-00  status 0x2F" in capsys.readouterr().out


def test_clear_one_then_all_and_read_dids_and_write_the_strategy(ecu, capsys):
    _, bus = ecu
    assert _json(capsys, "diag", *bus, "--clear-dtc", "U0111-87") == {"cleared": "U0111-87"}
    assert _json(capsys, "diag", *bus, "--clear-dtc") == {"cleared": "all"}
    values = _json(capsys, "diag", *bus, "--read-did", "vehicle_name", "calibration_id", "strategy")
    assert values == {"vehicle_name": "shuttle", "calibration_id": CALIBRATION.source_hash, "strategy": 2}
    assert _json(capsys, "diag", *bus, "--write-strategy", "uniform") == {"strategy": "uniform"}
    assert _json(capsys, "diag", *bus, "--read-did", "strategy") == {"strategy": 0}


@pytest.mark.parametrize(
    ("argv", "code", "message"),
    [
        (["--clear-dtc", "U9999-00"], EXIT_BAD_INPUT, "no DTC 'U9999-00'"),
        (["--read-did", "colour"], EXIT_BAD_INPUT, "no data identifier 'colour'"),
        (["--read-did", "soc", "--description", "{d}/empty.json"], EXIT_BAD_INPUT, "not JSON"),
        (["--read-did", "soc", "--description", "/dev/null"], EXIT_BAD_INPUT, "not a regular file"),
    ],
)
def test_a_wrong_request_is_one_line(ecu, capsys, tmp_path, argv, code, message):
    _, bus = ecu
    (tmp_path / "empty.json").write_bytes(b"")
    assert main(["diag", *bus, *(a.format(d=tmp_path) for a in argv)]) == code
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_a_refusal_names_its_nrc_and_silence_is_a_lost_peer(ecu, capsys, tmp_path):
    _, bus = ecu
    path = tmp_path / "desc.json"
    assert main(["diag", "--describe", str(path)]) == EXIT_OK
    doc = json.loads(path.read_text())
    doc["security"]["secret"] = "0x00000001"  # another build's secret
    path.write_text(json.dumps(doc))
    capsys.readouterr()
    assert main(["diag", *bus, "--description", str(path), "--write-strategy", "vnorm"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "refused SecurityAccess: NRC 0x35 InvalidKey" in err and err.count("\n") == 1
    assert main(["diag", "--interface", "virtual", "--channel", "nobody-here", "--read-dtc"]) == EXIT_PEER_LOST
    err = capsys.readouterr().err
    assert "no answer on 0x7E8" in err and err.count("\n") == 1
