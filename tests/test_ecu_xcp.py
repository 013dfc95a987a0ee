"""The ECU's XCP slave as a calibration tool sees it: pyxcp (the master) on the bus with the host C ECU as a
node, the generated A2L read by pya2ldb, the tables' bytes laid out by objutils (ASAM index modes, written apart
from this project), every value compared with the Python model's calibration through its lookups."""

from __future__ import annotations

import ctypes
import struct

import can
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from objutils import Section
from pyxcp.master import Master
from pyxcp.types import XcpResponseError

from firmware_model import cal_page, ecu_map, lookup
from firmware_model.calibration import CALIBRATION
from firmware_model.config import RX_NAMES, VDCLINK, VNORM
from firmware_model.vcu import Vcu
from hil.bench.vcu_node import VcuLogic
from hil.ecu.a2l import a2l_text
from hil.ecu.host_c import CEcuLogic
from hil.ecu.xcp_master import pyxcp_config
from tests.ecu_node import Ecu
from tests.xcp_slave import error_code, key_of

SECRETS = (0x5348_5554, 0x5445_4C45)  # as docs/design/xcp.md gives them


def test_the_tools_key_function_is_the_documented_one():
    from hil.ecu.xcp_master import RESOURCE_CALPAG, RESOURCE_DAQ, key

    for seed in (0, 1, 0xDEADBEEF, 0xFFFFFFFF):
        assert key(seed, RESOURCE_CALPAG) == key_of(seed, SECRETS[0])
        assert key(seed, RESOURCE_DAQ) == key_of(seed, SECRETS[1])


@pytest.fixture(scope="module")
def a2l(tmp_path_factory):
    """The A2L imported by pya2ldb (its session)."""
    import pya2l

    path = tmp_path_factory.mktemp("a2l") / "vcu.a2l"
    path.write_text(a2l_text(CALIBRATION), encoding="latin-1")
    return pya2l.import_a2l(str(path), in_memory=True)


@pytest.fixture
def ecu(vcu_c, request):
    e = Ecu(vcu_c, f"ecu-xcp-{request.node.name}")
    yield e
    e.close()


@pytest.fixture
def master(ecu, request):
    bus = can.Bus(interface="virtual", channel=f"ecu-xcp-{request.node.name}")
    with Master("can", config=pyxcp_config(), policy=None, transport_layer_interface=bus) as x:
        x.connect()
        yield x
    bus.shutdown()


def test_get_id_gives_the_a2ls_module_name_and_its_epk_at_its_address(master, a2l):
    from pya2l.api import inspect

    module = inspect.Module(a2l)
    mod_par = inspect.ModPar(a2l, None)
    assert master.identifier(1) == module.name
    assert master.identifier(5) == mod_par.epk
    assert master.shortUpload(len(mod_par.epk[:7]), mod_par.addrEpk[0]).decode() == mod_par.epk[:7]


def _read(master, address: int, n: int) -> bytes:
    master.setMta(address)
    out = b""
    while len(out) < n:
        out += master.upload(min(7, n - len(out)))
    return out


def _characteristic_array(master, a2l, name: str) -> np.ndarray:
    """A characteristic's values as a tool reads them: its address, type and shape from the A2L (pya2ldb), its
    bytes through XCP, laid out by objutils by the record layout's index mode; shape (…, Y, X)."""
    from pya2l.api import inspect

    c = inspect.Characteristic(a2l, name)
    shape = tuple(a.maxAxisPoints for a in c.axisDescriptions)  # (X, Y, Z)
    count = int(np.prod(shape))
    size = c.deposit.fnc_element_size
    section = Section(c.address, _read(master, c.address, count * size))
    return section.read_asam_ndarray(c.address, count, c.deposit.fnc_asam_dtype, shape=shape,
                                     byte_order="MSB_LAST", index_mode=c.deposit.fncValues.indexMode)  # fmt: skip


def _axis_raw(a2l, name: str) -> list[list[int]]:
    """Each axis's raw points (X first) from the A2L's FIX_AXIS_PAR_DIST."""
    from pya2l.api import inspect

    c = inspect.Characteristic(a2l, name)
    return [[a.fixAxisParDist.offset + i * a.fixAxisParDist.distance for i in range(a.fixAxisParDist.numberapo)]
            for a in c.axisDescriptions]  # fmt: skip


def test_a_gamma_cell_read_through_the_a2l_is_the_lookups_gamma_at_its_axis_points(master, a2l):
    """Row and column order proven: the cuboid's cell (X, Y, Z) is the gamma the model looks up at demand X,
    V_dc Y and speed Z (the cell's lower edge), for every cell; the map's likewise at V_norm."""
    cuboid = _characteristic_array(master, a2l, "gamma_vdclink")
    demand, vdc, speed = _axis_raw(a2l, "gamma_vdclink")
    assert cuboid.shape == (len(speed), len(vdc), len(demand))
    expected = np.array([[[lookup.gamma_raw(CALIBRATION, VDCLINK, s, v, d) for d in demand] for v in vdc]
                         for s in speed])  # fmt: skip
    assert np.array_equal(cuboid, expected)
    vnorm = _characteristic_array(master, a2l, "gamma_vnorm")
    demand, speed = _axis_raw(a2l, "gamma_vnorm")
    expected = np.array([[lookup.gamma_raw(CALIBRATION, VNORM, s, 0, d) for d in demand] for s in speed])
    assert np.array_equal(vnorm, expected)


def test_the_torque_limit_maps_read_through_the_a2l_are_the_limits_at_their_nodes(master, a2l):
    motoring = _characteristic_array(master, a2l, "motoring_limit")
    generating = _characteristic_array(master, a2l, "generating_limit")
    vdc, speed = _axis_raw(a2l, "motoring_limit")
    checked = 0
    for j, s in enumerate(speed):
        for i, v in enumerate(vdc):
            motoring_nm, generating_nm = lookup.torque_limits(CALIBRATION, s, v)
            assert generating[j, i] == generating_nm, (s, v)
            if s < CALIBRATION.max_speed_raw:  # at overspeed the lookup gives no traction, whatever the map
                assert motoring[j, i] == motoring_nm, (s, v)
                checked += 1
    assert checked >= len(vdc) * (len(speed) - 2)


def test_every_value_characteristic_reads_back_as_the_page_holds_it_converted_by_its_dbc_scaling(master, a2l):
    from pya2l.api import inspect

    page = cal_page.to_bytes(CALIBRATION)
    fields = {f.name: f for f in cal_page.layout(CALIBRATION)}
    for f in fields.values():
        if f.ctype != "i32":
            continue
        for i in range(f.count):
            name = f.name if f.count == 1 else f"{f.name}_{RX_NAMES[i]}"
            c = inspect.Characteristic(a2l, name)
            assert c.address == ecu_map.cal_address() + f.offset + 4 * i, name
            raw = int.from_bytes(master.shortUpload(4, c.address), "little", signed=True)
            assert raw == cal_page.field_values(CALIBRATION, f.name)[i] == int.from_bytes(
                page[f.offset + 4 * i : f.offset + 4 * i + 4], "little", signed=True), name
            lo, hi = f.limit(i)
            factor = c.compuMethod.int_to_physical(1) - c.compuMethod.int_to_physical(0)
            assert (c.lowerLimit, c.upperLimit) == pytest.approx((lo * factor, hi * factor)), name


def test_a_download_outside_the_calibration_page_or_beyond_a_limit_is_refused(master):
    master.cond_unlock("calpag")
    field = next(f for f in cal_page.layout(CALIBRATION) if f.name == "derate_q14")
    address = ecu_map.cal_address() + field.offset
    master.setCalPage(0x83, 0, 1)  # ECU and XCP on the working page
    for where, data, code in (
        (ecu_map.RAM_ADDRESS, b"\1", 0x24),  # the measurement area: ERR_ACCESS_DENIED
        (address, (field.limit(0)[1] + 1).to_bytes(4, "little"), 0x22),  # beyond the limit: ERR_OUT_OF_RANGE
        (ecu_map.ID_ADDRESS, b"x", 0x24),
    ):
        master.setMta(where)
        with pytest.raises(XcpResponseError) as e:
            master.download(data)
        assert error_code(e) == code, hex(where)
    master.setMta(address)
    master.download((4096).to_bytes(4, "little"))
    assert master.shortUpload(4, address) == (4096).to_bytes(4, "little")
    master.setCalPage(0x83, 0, 0)
    assert master.shortUpload(4, address) == (8192).to_bytes(4, "little")  # the reference page, untouched


def _xcp(logic: CEcuLogic, *data: int) -> bytes:
    logic.receive(can.Message(arbitration_id=0x6E0, data=bytes(data), is_extended_id=False))
    (answer,) = logic.replies()
    return bytes(answer.data)


def _unlocked_logic(lib) -> CEcuLogic:
    logic = CEcuLogic(ctypes.CDLL(str(lib)), VDCLINK)
    assert _xcp(logic, 0xFF, 0)[0] == 0xFF
    seed = _xcp(logic, 0xF8, 0, 0x01)
    key = key_of(int.from_bytes(seed[2:6], "little"), SECRETS[0])
    assert _xcp(logic, 0xF7, 4, *key.to_bytes(4, "little"))[:2] == bytes([0xFF, 0x04])  # CAL/PAG unlocked
    assert _xcp(logic, 0xEB, 0x83, 0, 1)[0] == 0xFF  # the ECU and the tool on the working page
    return logic


PAGE = cal_page.layout(CALIBRATION)
PAGE_BYTES = cal_page.page_size(PAGE)
_actions = st.lists(st.one_of(
    st.tuples(st.just("download"), st.integers(-8, PAGE_BYTES + 8), st.binary(min_size=1, max_size=6)),
    st.tuples(st.just("field"), st.sampled_from(PAGE), st.integers(-(2**31), 2**31 - 1)),
    st.tuples(st.just("page"), st.integers(0, 1), st.just(b"")),
    st.tuples(st.just("step"), st.integers(0, 2**16), st.just(b"")),
), min_size=5, max_size=40)  # fmt: skip


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(actions=_actions)
def test_no_download_makes_the_ecu_leave_its_limits_and_python_follows_every_page_it_takes(vcu_c, actions):
    """Random downloads (anywhere around the page, any bytes; a field set to any int32) and page switches between
    steps of healthy driving: the slave takes exactly what the model's rule (`cal_page.check_write`) takes, the
    working page stays within every limit, the Python model on the page the ECU uses answers frame for frame,
    and no torque command leaves the motor's limits."""
    from tests.vcu_inputs import HEALTHY, PlantFrames

    logic = _unlocked_logic(vcu_c)
    python, frames = VcuLogic(Vcu(CALIBRATION, VDCLINK)), PlantFrames()
    working, ecu_page = bytearray(cal_page.to_bytes(CALIBRATION)), 1
    top, bottom = max(CALIBRATION.motoring_limit), -max(CALIBRATION.generating_limit)
    cal_address = ecu_map.cal_address()
    k = 0
    for kind, a, b in [("step", 1, b"")] * 25 + actions:  # NORMAL first (the mode recovers after 20 steps)
        if kind in ("download", "field"):
            offset, data = (a, b) if kind == "download" else (a.offset, struct.pack(
                {"i32": "<i", "u16": "<H", "u8": "<B"}[a.ctype], b % (1 << 8 * a.size) if a.ctype != "i32" else b))
            try:
                cal_page.check_write(PAGE, working, offset, data)
                expected = 0xFF
            except cal_page.PageError as refused:
                expected = 0x22 if "OUT_OF_RANGE" in str(refused) else 0x24
            _xcp(logic, 0xF6, 0, 0, 0, *((cal_address + offset) % 2**32).to_bytes(4, "little"))
            answer = _xcp(logic, 0xF0, len(data), *data)
            assert (answer[0] if answer[0] == 0xFF else answer[1]) == expected, (offset, data.hex())
            if expected == 0xFF:
                working[offset : offset + len(data)] = data
        elif kind == "page":
            assert _xcp(logic, 0xEB, 0x01, 0, a)[0] == 0xFF
            ecu_page = a
        else:
            python.vcu.calibrate(bytes(working) if ecu_page == 1 else cal_page.to_bytes(CALIBRATION))
            step_frames = frames.step(k, HEALTHY if a % 3 else HEALTHY.__class__(**{
                **HEALTHY.__dict__, "drv_torque": -8000, "inv_speed": [20000] * 4}))
            c_out, py_out = [], []
            for msg in step_frames:
                for node, out in ((logic, c_out), (python, py_out)):
                    tick = node.receive(msg)
                    if tick >= 0:
                        out += node.on_tick(tick)
            assert [(f.arbitration_id, bytes(f.data)) for f in c_out] == \
                   [(f.arbitration_id, bytes(f.data)) for f in py_out], k  # fmt: skip
            for f in c_out:
                if f.arbitration_id in (0xA0, 0xA1, 0xA2, 0xA3):
                    assert bottom <= struct.unpack_from("<h", bytes(f.data), 2)[0] <= top
            k += 1
        state = bytes(logic._state)
        assert state[cal_address - ecu_map.RAM_ADDRESS :][:PAGE_BYTES] == bytes(working)
        cal_page.check_write(PAGE, working, 0, bytes(working[: PAGE[-1].offset + PAGE[-1].count]))  # all in limits


def test_before_connect_the_ecu_answers_no_xcp_command_and_files_nothing(vcu_c):
    """XCP part 2: a slave not connected stays silent; the command is neither accepted nor rejected."""
    logic = CEcuLogic(ctypes.CDLL(str(vcu_c)), VDCLINK)
    for command in ((0xFD,), (0xF4, 4, 0, 0, 0, 0, 0, 0x20), (0xF0, 1, 7)):
        assert logic.receive(can.Message(arbitration_id=0x6E0, data=bytes(command), is_extended_id=False)) == -1
        assert logic.replies() == []
    assert logic.counts.accepted == 0 and list(logic.counts.rejected) == [0] * 7


def test_no_xcp_upload_reaches_the_secoc_keys_however_the_tool_is_unlocked(master, tmp_path):
    """The keys sit at the end of ecu_t, beyond the measurement area and the calibration segment: an upload
    there, or one that runs into them from the state before, is refused (the offsets from gcc, not the map)."""
    import subprocess

    from hil.ecu.host_c import write_ecu_sources

    write_ecu_sources(tmp_path, CALIBRATION)
    probe = tmp_path / "probe.c"
    probe.write_text('#include <stddef.h>\n#include <stdio.h>\n#include "ecu.h"\nint main(void) { '
                     'printf("%zu %zu\\n", offsetof(ecu_t, secoc_keys), sizeof(ecu_t)); return 0; }\n')  # fmt: skip
    exe = tmp_path / "probe"
    subprocess.run(["gcc", f"-I{tmp_path}", "-o", str(exe), str(probe)], check=True, capture_output=True)
    keys_at, size = map(int, subprocess.check_output([str(exe)], text=True).split())
    assert ecu_map.cal_address() + cal_page.page_size(cal_page.layout(CALIBRATION)) <= ecu_map.RAM_ADDRESS + keys_at
    master.cond_unlock("calpag")
    master.cond_unlock("daq")
    assert len(master.shortUpload(4, ecu_map.RAM_ADDRESS)) == 4  # the measurement area reads
    for where in (keys_at, keys_at + 16, size - 4, keys_at - 2):
        with pytest.raises(XcpResponseError) as e:
            master.shortUpload(4, ecu_map.RAM_ADDRESS + where)
        assert error_code(e) == 0x24, hex(where)  # ERR_ACCESS_DENIED: no region of the map holds it
