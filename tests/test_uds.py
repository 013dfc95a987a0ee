"""The ECU's UDS server as a workshop tester sees it: udsoncan's Client over can-isotp on a virtual bus with the
host C ECU as a node (running its 10 ms steps with no plant, so its communication DTCs fail as at a bench with
nothing connected). Expected answers are ISO 14229-1:2020's, written here from the standard's rules."""

from __future__ import annotations

import shutil
from pathlib import Path

import can
import pytest
from udsoncan.exceptions import NegativeResponseException

from firmware_model.calibration import CALIBRATION
from firmware_model.config import VDCLINK, VNORM
from tests.ecu_node import Ecu
from tests.uds_tester import FUNCTIONAL, SNAPSHOT_DIDS, key_of, open_tester, raw

STALE = ["U1100-00", "U0111-00", "U0111-87", "U029A-00", "U029B-00", "U029C-00", "U029D-00"]  # no plant: lost


@pytest.fixture(scope="module")
def firmware(tmp_path_factory):
    if shutil.which("qemu-system-arm") is None or shutil.which("arm-none-eabi-gcc") is None:
        pytest.skip("needs qemu-system-arm and gcc-arm-none-eabi (.ci/run installs them)")
    from hil.ecu.target_build import build_firmware

    return build_firmware(CALIBRATION, cache=tmp_path_factory.mktemp("pil"))


def _make(kind: str, request, channel: str, nv: Path) -> Ecu:
    """The host C ECU, or the Cortex-M4 firmware in QEMU (its DTC memory in the file nv either way)."""
    if kind == "c":
        return Ecu(request.getfixturevalue("vcu_c"), channel, nv_file=nv)
    from hil.ecu.pil import PilVcu

    return Ecu(PilVcu(request.getfixturevalue("firmware"), VDCLINK, nv_file=nv).node_logic(), channel)


@pytest.fixture(params=["c", "pil"])
def ecu(request, tmp_path):
    """Both ECUs, for the flows a tester goes through; the NRC tables run on the host C (the same C)."""
    e = _make(request.param, request, f"uds-{request.node.name}", tmp_path / "dtc.nv")
    e.run()
    yield e
    e.close()


@pytest.fixture
def c_ecu(vcu_c, request, tmp_path):
    e = Ecu(vcu_c, f"uds-{request.node.name}", nv_file=tmp_path / "dtc.nv")
    e.run()
    yield e
    e.close()


def _tester(request):
    bus = can.Bus(interface="virtual", channel=f"uds-{request.node.name}")
    with open_tester(bus) as pair:
        yield pair
    bus.shutdown()


@pytest.fixture
def c_uds(c_ecu, request):
    yield from _tester(request)


@pytest.fixture
def uds(ecu, request):
    yield from _tester(request)


def _nrc(call, *args) -> int:
    with pytest.raises(NegativeResponseException) as e:
        call(*args)
    return e.value.response.code


def test_the_identification_dids_give_version_calibration_hash_and_vehicle(uds):
    client, _ = uds
    values = client.read_data_by_identifier([0xF189, 0xF182, 0xF197]).service_data.values
    assert values[0xF189].startswith("shuttle-hil ")
    assert values[0xF182].strip() == CALIBRATION.source_hash
    assert values[0xF197].strip() == "shuttle"


def test_session_control_gives_p2_and_p2_star_and_the_extended_session_opens_security(uds):
    client, _ = uds
    assert _nrc(client.request_seed, 1) == 0x7F  # serviceNotSupportedInActiveSession: default session
    response = client.change_session(3)
    assert (response.service_data.p2_server_max, response.service_data.p2_star_server_max) == (0.05, 5.0)
    assert len(client.request_seed(1).service_data.seed) == 4


def test_the_documented_key_unlocks_and_three_wrong_keys_lock_out_for_ten_seconds(uds, ecu):
    client, _ = uds
    client.change_session(3)
    ecu.pause()
    client.tester_present()
    for expected in (0x35, 0x35, 0x36):  # invalidKey twice, then exceededNumberOfAttempts
        seed = int.from_bytes(client.request_seed(1).service_data.seed, "big")
        assert _nrc(client.send_key, 2, (key_of(seed) ^ 1).to_bytes(4, "big")) == expected
    assert _nrc(client.request_seed, 1) == 0x37  # requiredTimeDelayNotExpired
    for _ in range(10):
        ecu.step(99)
        client.tester_present()  # S3: the session lives on
    assert _nrc(client.request_seed, 1) == 0x37  # 990 steps: 100 ms to go
    ecu.step(10)
    client.unlock_security_access(1)  # the documented algorithm's key
    assert client.request_seed(1).service_data.seed == b"\0\0\0\0"  # unlocked: a zero seed (10.4.1)


def test_a_key_without_a_seed_is_a_sequence_error(c_uds):
    client, _ = c_uds
    client.change_session(3)
    assert _nrc(client.send_key, 2, b"\1\2\3\4") == 0x24


def test_the_strategy_is_written_only_in_the_extended_session_unlocked_and_read_back(uds):
    client, _ = uds
    assert client.read_data_by_identifier([0x0106]).service_data.values[0x0106] == VDCLINK
    assert _nrc(client.write_data_by_identifier, 0x0106, VNORM) == 0x7F
    client.change_session(3)
    assert _nrc(client.write_data_by_identifier, 0x0106, VNORM) == 0x33  # securityAccessDenied
    client.unlock_security_access(1)
    assert _nrc(client.write_data_by_identifier, 0x0106, 7) == 0x31  # not a strategy
    client.write_data_by_identifier(0x0106, VNORM)
    assert client.read_data_by_identifier([0x0106]).service_data.values[0x0106] == VNORM


def test_with_no_plant_the_lost_nodes_are_confirmed_dtcs_with_their_snapshot_and_counters(uds, ecu):
    client, _ = uds
    ecu.step(5)
    confirmed = client.get_dtc_by_status_mask(0x08).service_data.dtcs
    assert [d.id_iso() for d in confirmed] == STALE
    assert {d.status.get_byte_as_int() for d in confirmed} == {0x2F}  # failing now, this cycle, since the clear
    assert client.get_number_of_dtc_by_status_mask(0x08).service_data.dtc_count == len(STALE)
    supported = client.get_supported_dtc().service_data.dtcs
    assert len(supported) == 16 and supported[0].id_iso() == "U1100-00"
    snapshot = client.get_dtc_snapshot_by_dtc_number(0xC11100, record_number=1).service_data.dtcs[0].snapshots
    assert [s.did for s in snapshot] == list(SNAPSHOT_DIDS)
    values = {s.did: s.data for s in snapshot}
    assert values[0x0101] == (0, 0, 0, 0) and values[0x0105] == 2  # standing; the step that saw it went SAFE
    extended = client.get_dtc_extended_data_by_dtc_number(0xC11100, 0xFF, data_size=1).service_data.dtcs[0]
    assert [(e.record_number, e.raw_data) for e in extended.extended_data] == [(1, b"\x01"), (2, b"\x00")]


def test_clear_answers_response_pending_then_positive_once_stored_and_the_dtcs_come_back(uds, ecu):
    client, conn = uds
    ecu.pause()
    ecu.step(2)
    conn.empty_rxqueue()
    conn.send(b"\x14\xff\xff\xff")
    assert conn.wait_frame(timeout=2.0) == b"\x7f\x14\x78"  # responsePending: the memory is being stored
    assert conn.wait_frame(timeout=2.0) == b"\x54"  # stored (the node's file, the firmware's emulated flash)
    ecu.step()
    assert client.get_dtc_by_status_mask(0xFF).service_data.dtcs[0].status.get_byte_as_int() == 0x2F  # again
    ecu.run()
    client.clear_dtc(0x000000 | 0xC11100)  # one DTC, through udsoncan's handling of 0x78


@pytest.mark.parametrize(
    ("request_bytes", "response"),
    [
        (b"\x31\x01\xff\x00", b"\x7f\x31\x11"),  # RoutineControl: serviceNotSupported
        (b"\x10\x02", b"\x7f\x10\x12"),  # programming session: subFunctionNotSupported
        (b"\x10", b"\x7f\x10\x13"),
        (b"\x10\x01\x00", b"\x7f\x10\x13"),
        (b"\x11\x01", b"\x7f\x11\x7e"),  # hardReset: not in the default session
        (b"\x11\x03", b"\x7f\x11\x12"),
        (b"\x27\x01", b"\x7f\x27\x7f"),
        (b"\x2e\x01\x06\x01", b"\x7f\x2e\x7f"),
        (b"\x85\x02", b"\x7f\x85\x7f"),
        (b"\x22\x12\x34", b"\x7f\x22\x31"),  # no such DID
        (b"\x22\xf1", b"\x7f\x22\x13"),
        (b"\x22", b"\x7f\x22\x13"),
        (b"\x19\x03", b"\x7f\x19\x12"),
        (b"\x19\x02", b"\x7f\x19\x13"),
        (b"\x19\x0a\x00", b"\x7f\x19\x13"),
        (b"\x19\x04\x12\x34\x56\x01", b"\x7f\x19\x31"),  # no such DTC
        (b"\x19\x04\xc1\x11\x00\x02", b"\x7f\x19\x31"),  # no such snapshot record
        (b"\x19\x06\xc1\x11\x00\x03", b"\x7f\x19\x31"),  # no such extended data record
        (b"\x14\xff\xff", b"\x7f\x14\x13"),
        (b"\x14\x12\x34\x56", b"\x7f\x14\x31"),
        (b"\x3e\x01", b"\x7f\x3e\x12"),
        (b"\x3e\x00\x00", b"\x7f\x3e\x13"),
        (b"\x3e\x80", None),  # suppressPosRspMsgIndicationBit
    ],
)
def test_a_wrong_request_in_the_default_session_gets_its_nrc(c_uds, request_bytes, response):
    assert raw(c_uds[1], request_bytes, timeout_s=0.5 if response is None else 2.0) == response


@pytest.mark.parametrize(
    ("request_bytes", "response"),
    [
        (b"\x27\x03", b"\x7f\x27\x12"),
        (b"\x27\x01\x00", b"\x7f\x27\x13"),
        (b"\x27\x02\x00", b"\x7f\x27\x13"),
        (b"\x2e\x01\x06\x01", b"\x7f\x2e\x33"),  # locked
        (b"\x2e\xf1\x89\x41", b"\x7f\x2e\x31"),  # not writable
        (b"\x2e\x01\x06", b"\x7f\x2e\x13"),
        (b"\x85\x03", b"\x7f\x85\x12"),
        (b"\x85\x02\x12\x34\x56", b"\x7f\x85\x31"),
        (b"\x85\x02\x00", b"\x7f\x85\x13"),
        (b"\x85\x82", None),
        (b"\x10\x83", None),
    ],
)
def test_a_wrong_request_in_the_extended_session_gets_its_nrc(c_uds, request_bytes, response):
    client, conn = c_uds
    client.change_session(3)
    assert raw(conn, request_bytes, timeout_s=0.5 if response is None else 2.0) == response


def test_a_write_of_the_wrong_length_unlocked_is_refused_before_its_value(c_uds):
    client, conn = c_uds
    client.change_session(3)
    client.unlock_security_access(1)
    assert raw(conn, b"\x2e\x01\x06\x01\x00") == b"\x7f\x2e\x13"


def test_the_extended_session_ends_after_five_seconds_without_a_request(uds, ecu):
    client, conn = uds
    ecu.pause()
    client.change_session(3)
    ecu.step(499)
    assert raw(conn, b"\x27\x01")[:2] == b"\x67\x01"  # 4.99 s: still extended (and the request restarts S3)
    ecu.step(500)
    assert raw(conn, b"\x27\x01") == b"\x7f\x27\x7f"


def test_functional_requests_get_answers_but_none_of_the_quiet_nrcs(c_ecu, request):
    bus = can.Bus(interface="virtual", channel=f"uds-{request.node.name}")
    with open_tester(bus, txid=FUNCTIONAL) as (_, conn):
        assert raw(conn, b"\x3e\x00") == b"\x7e\x00"
        assert raw(conn, b"\x10\x03")[:2] == b"\x50\x03"
        for quiet in (b"\x22\x12\x34", b"\x31\x01\xff\x00", b"\x10\x02", b"\x11\x05"):  # 0x31, 0x11, 0x12
            assert raw(conn, quiet, timeout_s=0.3) is None
        assert raw(conn, b"\x19\x02") == b"\x7f\x19\x13"  # the others are answered
    bus.shutdown()


@pytest.mark.parametrize("kind", ["c", "pil"])
def test_ecu_reset_restarts_in_the_default_session_keeping_the_dtcs_across_a_power_cycle(kind, request, tmp_path):
    channel = f"uds-{request.node.name}"
    nv = tmp_path / "dtc.nv"
    ecu = _make(kind, request, channel, nv)
    bus = can.Bus(interface="virtual", channel=channel)
    with open_tester(bus) as (client, _):
        ecu.step(3)
        client.change_session(3)
        client.ecu_reset(1)
        ecu.step()
        assert _nrc(client.request_seed, 1) == 0x7F  # back in the default session
        dtcs = client.get_dtc_by_status_mask(0xFF).service_data.dtcs
        assert [d.id_iso() for d in dtcs][: len(STALE)] == STALE
        ecu.close()
        ecu = _make(kind, request, channel, nv)  # power off and on (QEMU restarted): the memory read back
        kept = client.get_dtc_by_status_mask(0x08).service_data.dtcs
        assert [d.id_iso() for d in kept] == STALE
        assert {d.status.get_byte_as_int() for d in kept} == {0x6D}  # a new cycle: not yet tested, failed before
    ecu.close()
    bus.shutdown()
