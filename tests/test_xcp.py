"""The ECU's XCP slave against pyxcp on python-can's virtual bus: CONNECT and GET_ID, uploads inside the map and
nothing outside it, BUILD_CHECKSUM against zlib, seed and key, calibration pages, every parameter's limits, and
the standard's answers to unknown, early and malformed commands (the harness: tests/xcp_slave.py)."""

from __future__ import annotations

import zlib

import can
import pytest
from pyxcp.master import Master
from pyxcp.types import XcpResponseError, XcpTimeoutError

from tests.xcp_slave import CAL, IDS, MEAS, SECRETS, config, error_code, key_of


@pytest.fixture
def master(xcp_slave):
    bus = can.Bus(interface="virtual", channel=xcp_slave.channel)
    with Master("can", config=config(), policy=None, transport_layer_interface=bus) as x:
        x.connect()
        yield x
    bus.shutdown()



def test_connect_says_what_the_slave_is_and_get_id_names_the_a2l_and_the_epk(master):
    props = master.slaveProperties
    assert (props.maxCto, props.maxDto, props.byteOrder, props.addressGranularity) == (8, 8, "INTEL", "BYTE")
    assert props.supportsCalpag and props.supportsDaq and not props.supportsPgm and not props.supportsStim
    assert master.identifier(0) == "shuttle-hil test slave"
    assert master.identifier(1) == "test_a2l"
    assert master.identifier(5) == "EPK 0123456789abcdef"
    assert master.getId(3).length == 0  # an identification the slave does not have: length 0
    status = master.getStatus()
    assert status.resourceProtectionStatus.calpag and status.resourceProtectionStatus.daq  # locked after CONNECT


def test_uploads_read_the_map_and_refuse_what_lies_outside_it(master, xcp_slave):
    xcp_slave.lib.t_meas().contents[:10] = list(range(1, 11))
    assert master.shortUpload(7, MEAS) == bytes(range(1, 8))
    master.setMta(MEAS)
    assert master.upload(3) + master.upload(7) == bytes(range(1, 11))  # the MTA moves on
    assert master.shortUpload(2, CAL) == bytes([50, 0])  # the reference page until SET_CAL_PAGE
    for address, n in ((MEAS + 63, 2), (MEAS - 1, 1), (0x0, 1), (0xFFFFFFFF, 2), (CAL + 64, 1)):
        with pytest.raises(XcpResponseError) as e:
            master.shortUpload(n, address)
        assert error_code(e) == 0x24, hex(address)  # ERR_ACCESS_DENIED: nothing read past the map
    with pytest.raises(XcpResponseError) as e:
        master.shortUpload(8, MEAS)  # more than one frame carries
    assert error_code(e) == 0x22


def test_build_checksum_is_zlibs_crc32_of_the_block(master, xcp_slave):
    xcp_slave.lib.t_meas().contents[:64] = [(7 * i) & 0xFF for i in range(64)]
    master.setMta(MEAS)
    checksum = master.buildChecksum(64)
    assert checksum.checksumType == "XCP_CRC_32"
    assert checksum.checksum == zlib.crc32(bytes((7 * i) & 0xFF for i in range(64)))
    master.setMta(MEAS + 1)
    with pytest.raises(XcpResponseError) as e:
        master.buildChecksum(64)  # one byte past the area
    assert error_code(e) == 0x24


def test_calibration_needs_the_key_and_the_working_page(master, xcp_slave):
    working = xcp_slave.lib.t_working().contents
    master.setMta(CAL)
    with pytest.raises(XcpResponseError) as e:
        master.download(b"\x07")
    assert error_code(e) == 0x25  # ERR_ACCESS_LOCKED
    master.cond_unlock("calpag")
    assert not master.getStatus().resourceProtectionStatus.calpag
    master.setMta(CAL)
    with pytest.raises(XcpResponseError) as e:
        master.download(b"\x07")  # the master still sees the reference page: flash
    assert error_code(e) == 0x23  # ERR_WRITE_PROTECTED
    master.setCalPage(0x02, 0, 1)  # XCP access to the working page; the ECU still reads the reference
    master.setMta(CAL)
    master.download(b"\x07")
    assert working[0] == 7 and xcp_slave.lib.t_reference().contents[0] == 50
    assert master.getCalPage(0x01, 0) == 0 and master.getCalPage(0x02, 0) == 1 and xcp_slave.lib.t_ecu_page() == 0
    master.setCalPage(0x81, 0, 1)  # every segment, ECU access: the VCU now reads the working page
    assert xcp_slave.lib.t_ecu_page() == 1
    master.copyCalPage(0, 0, 0, 1)  # reference -> working
    assert working[0] == 50
    with pytest.raises(XcpResponseError) as e:
        master.copyCalPage(0, 1, 0, 0)
    assert error_code(e) == 0x23
    for args, code in (((0x04, 0, 1), 0x27), ((0x01, 1, 1), 0x28), ((0x01, 0, 2), 0x26)):
        with pytest.raises(XcpResponseError) as e:
            master.setCalPage(*args)
        assert error_code(e) == code, args


@pytest.mark.parametrize(
    ("offset", "data", "code"),
    [
        (0, b"\x65", 0x22),  # u8 [0, 100]: 101
        (2, (-1001).to_bytes(2, "little", signed=True), 0x22),  # i16 [-1000, 1000]
        (2, (1000).to_bytes(2, "little", signed=True), None),
        (2, (-1000).to_bytes(2, "little", signed=True), None),
        (3, b"\x7f", 0x22),  # the high byte alone: 0x7F00 + the low byte 0 = 32512
        (8, (100001).to_bytes(4, "little", signed=True), 0x22),
        (8, (-100000).to_bytes(4, "little", signed=True), None),
        (12, (-51).to_bytes(1, "little", signed=True), 0x22),  # i8 [-50, 50]
        (12, (-50).to_bytes(1, "little", signed=True), None),
        (1, b"\x00", 0x24),  # a byte no parameter owns
        (30, b"\xc8\xc8\x00", 0x24),  # two cells and a byte past the table
        (16, bytes([200] * 6), None),
        (16, bytes([200, 201]), 0x22),
        (60, b"\x00" * 6, 0x24),  # past the segment's end
    ],
)
def test_a_download_outside_its_parameters_limits_is_refused_whole(master, xcp_slave, offset, data, code):
    working = xcp_slave.lib.t_working().contents
    before = bytes(working)
    master.cond_unlock("calpag")
    master.setCalPage(0x02, 0, 1)
    master.setMta(CAL + offset)
    if code is None:
        master.download(data)
        assert bytes(working) == before[:offset] + data + before[offset + len(data) :]
    else:
        with pytest.raises(XcpResponseError) as e:
            master.download(data)
        assert error_code(e) == code
        assert bytes(working) == before  # nothing written


def test_a_download_into_the_measurement_area_or_the_identification_is_denied(master, xcp_slave):
    master.cond_unlock("calpag")
    master.setCalPage(0x03, 0, 1)
    for address in (MEAS, IDS, CAL - 1):
        master.setMta(address)
        with pytest.raises(XcpResponseError) as e:
            master.download(b"\x00")
        assert error_code(e) == 0x24, hex(address)
    assert bytes(xcp_slave.lib.t_meas().contents) == bytes(64)


def test_a_wrong_key_is_refused_and_ends_the_session(master, xcp_slave):
    seed = master.getSeed(0, 1)
    assert seed.length == 4
    with pytest.raises(XcpResponseError) as e:
        master.unlock(4, key_of(int.from_bytes(bytes(seed.seed), "little"), SECRETS[0] ^ 1).to_bytes(4, "little"))
    assert error_code(e) == 0x25
    with pytest.raises(XcpTimeoutError):
        master.getStatus()  # disconnected: silent until the next CONNECT
    master.connect()
    assert master.getStatus().resourceProtectionStatus.calpag  # locked again


def test_the_standards_answers_to_unknown_early_and_malformed_commands(xcp_slave):
    assert xcp_slave.command(bytes([0xFD])) is None  # before CONNECT: silence
    assert xcp_slave.command(b"") is None
    assert xcp_slave.command(bytes([0xFF, 0x00]))[:4] == bytes([0xFF, 0x05, 0x80, 0x08])
    assert xcp_slave.command(bytes([0xFC])) == bytes([0xFE, 0x00])  # SYNCH: ERR_CMD_SYNCH
    assert xcp_slave.command(bytes([0xC9])) == bytes([0xFE, 0x20])  # PROGRAM_MAX: ERR_CMD_UNKNOWN
    assert xcp_slave.command(bytes([0xF4, 0x01])) == bytes([0xFE, 0x21])  # SHORT_UPLOAD without its address
    assert xcp_slave.command(bytes([0xF7, 0x04, 1, 2, 3, 4])) == bytes([0xFE, 0x29])  # UNLOCK before GET_SEED
    assert xcp_slave.command(bytes([0xF8, 0x00, 0x10])) == bytes([0xFE, 0x22])  # GET_SEED of PGM: not a resource
    assert xcp_slave.command(bytes([0xD6])) == bytes([0xFE, 0x25])  # FREE_DAQ, DAQ locked
    assert xcp_slave.command(bytes([0xF6, 0, 0, 1, 0, 0, 1, 0])) == bytes([0xFE, 0x22])  # SET_MTA, extension 1


