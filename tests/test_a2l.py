"""The ECU's A2L as files and tools see it: the `a2l` verb's file imported and validated by pya2ldb, its
conversions the vehicle's DBC steps, its addresses the host and Cortex-M4 compilers' layout of the ECU's state
and the firmware ELF's symbols."""

from __future__ import annotations

import shutil
import struct
import subprocess
from pathlib import Path

import pytest

from firmware_model import cal_page, ecu_map
from firmware_model.calibration import CALIBRATION
from firmware_model.config import RX_NAMES
from hil.ecu.a2l import a2l_text


@pytest.mark.parametrize("vehicle", ["shuttle", "orion-bus"])
def test_the_a2l_verb_writes_an_a2l_that_pya2ldb_imports_and_validates_without_a_message(tmp_path, capfd, vehicle):
    import pya2l
    from pya2l.api.validate import Validator

    from hil.cli.main import main

    out = tmp_path / f"{vehicle}.a2l"
    assert main(["a2l", "--vehicle", vehicle, "--out", str(out)]) == 0
    assert "EPK" in capfd.readouterr().out
    db = pya2l.import_a2l(str(out), in_memory=True)
    said = capfd.readouterr()
    assert "error" not in (said.out + said.err).lower()  # pya2ldb prints its parse errors, it does not raise
    assert list(Validator(db)()) == []


def test_the_a2ls_conversions_are_the_vehicles_dbc_steps(tmp_path):
    """orion-bus's wire carries 3x the shuttle's torque step: its A2L converts by 0.03 Nm, its limits too."""
    import pya2l
    from pya2l.api import inspect

    from dbc.scaling import Scales
    from dbc.scaling import database as vehicle_database
    from firmware_model.calib import load
    from hil.cli.main import main

    assert main(["tables", "--vehicle", "orion-bus", "--out", str(tmp_path), "--quiet"]) == 0
    cal = load(tmp_path / "calibration.json")
    a2l = next(tmp_path.glob("shuttle_vcu_*.a2l"))  # beside the ECU's sources, named as GET_ID names it
    db = pya2l.import_a2l(str(a2l), in_memory=True)
    setpoint = vehicle_database(Scales(*cal.wire_steps)).get_message_by_name("VCU_TRQ_CMD_FL").get_signal_by_name(
        "TrqCmd_Setpoint")  # fmt: skip
    rate = inspect.Characteristic(db, "rate_per_tick")
    assert setpoint.scale == pytest.approx(0.03)
    assert rate.compuMethod.int_to_physical(cal.rate_per_tick) == pytest.approx(cal.rate_per_tick * setpoint.scale)
    measured = inspect.Measurement(db, "out_setpoint_fl")
    assert measured.compuMethod.int_to_physical(1000) == pytest.approx(1000 * setpoint.scale)


def _c_member(name: str) -> str:
    """The ecu_t member a measurement names, written from ecu.h and vcu.h."""
    wheels = {f"_{w}": i for i, w in enumerate(("fl", "fr", "rl", "rr"))}
    rejections = ("unknown_id", "wrong_dlc", "bad_crc", "counter_repeat", "counter_jump", "out_of_range",
                  "authentication")  # fmt: skip
    prefix, _, rest = name.partition("_")
    if prefix == "counts":
        if rest.startswith("rejected_"):
            return f"counts.rejected[{rejections.index(rest[len('rejected_'):])}]"
        return f"counts.{rest}"
    base = {"mailbox": "inputs", "store": "vcu.store", "out": "out", "vcu": "vcu"}[prefix]
    if rest.startswith("age_"):
        return f"vcu.age[{RX_NAMES.index(rest[4:])}]"
    for suffix, i in wheels.items():
        if rest.endswith(suffix) and (rest.startswith("inv_") or rest.startswith("setpoint")):
            return f"{base}.{rest[: -len(suffix)]}[{i}]"
    return f"{base}.{rest}"


def _probe(out: Path) -> Path:
    members = [_c_member(v.name) for v in ecu_map.measurements()]
    probe = out / "probe.c"
    probe.write_text('#include <stddef.h>\n#include <stdint.h>\n#include "ecu.h"\n'
                     "const uint32_t probe[] = {\n"
                     + "".join(f"    (uint32_t)offsetof(ecu_t, {m}),\n" for m in members)
                     + "    (uint32_t)offsetof(ecu_t, working), (uint32_t)sizeof(gt_cal_t)};\n")  # fmt: skip
    return probe


def _expected() -> list[int]:
    return [v.offset for v in ecu_map.measurements()] + [ecu_map.measurement_bytes(),
                                                          cal_page.page_size(cal_page.layout(CALIBRATION))]


def test_the_measurement_map_is_the_host_compilers_layout_of_the_ecus_state(tmp_path):
    from hil.ecu.host_c import write_ecu_sources

    write_ecu_sources(tmp_path, CALIBRATION)
    probe = _probe(tmp_path)
    main = tmp_path / "main.c"
    main.write_text('#include <stdio.h>\n#include <stdint.h>\nextern const uint32_t probe[];\n'
                    f"int main(void) {{ for (int i = 0; i < {len(_expected())}; i++) printf(\"%u\\n\", probe[i]);"
                    " return 0; }\n")  # fmt: skip
    exe = tmp_path / "probe"
    subprocess.run(["gcc", f"-I{tmp_path}", "-o", str(exe), str(probe), str(main)], check=True, capture_output=True)
    assert [int(x) for x in subprocess.check_output([str(exe)], text=True).split()] == _expected()


@pytest.mark.skipif(shutil.which("arm-none-eabi-gcc") is None, reason="needs gcc-arm-none-eabi")
def test_the_firmwares_symbols_and_layout_sit_at_the_a2ls_addresses(tmp_path):
    """The ELF's `ecu` at the map's RAM address, its identification at ID_ADDRESS, the EPK where ADDR_EPK says,
    and ecu_t's members at the map's offsets as the Cortex-M4 compiler lays them out."""
    from hil.ecu.host_c import write_ecu_sources
    from hil.ecu.target_build import build_firmware

    fw = build_firmware(CALIBRATION, cache=tmp_path / "cache")
    symbols = {}
    for line in subprocess.check_output(["arm-none-eabi-nm", "-S", str(fw.elf)], text=True).splitlines():
        parts = line.split()
        if len(parts) == 4:
            symbols[parts[3]] = (int(parts[0], 16), int(parts[1], 16))
    assert symbols["ecu"][0] == ecu_map.RAM_ADDRESS
    assert symbols["cal_map_ids"][0] == ecu_map.ID_ADDRESS
    assert symbols["gt_cal_reference"][1] == cal_page.page_size(cal_page.layout(CALIBRATION))
    src = tmp_path / "src"
    write_ecu_sources(src, CALIBRATION)
    obj = tmp_path / "probe.o"
    subprocess.run(["arm-none-eabi-gcc", "-mcpu=cortex-m4", "-mthumb", "-O2", f"-I{src}", "-c", "-o", str(obj),
                    str(_probe(src))], check=True, capture_output=True)  # fmt: skip
    raw = tmp_path / "probe.bin"
    subprocess.run(["arm-none-eabi-objcopy", "-O", "binary", "-j", ".rodata", str(obj), str(raw)], check=True)
    data = raw.read_bytes()
    assert list(struct.unpack(f"<{len(data) // 4}I", data)) == _expected()
    a2l = a2l_text(CALIBRATION)
    epk_address = int(a2l.split("ADDR_EPK ")[1].split()[0], 16)
    ids = subprocess.check_output(["arm-none-eabi-objcopy", "-O", "binary", "-j", ".xcp_id", str(fw.elf),
                                   "/dev/stdout"])  # fmt: skip
    epk = a2l.split('EPK "')[1].split('"')[0]
    at = epk_address - ecu_map.ID_ADDRESS
    assert ids[at : at + len(epk)].decode() == epk
