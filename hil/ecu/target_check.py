"""Cortex-M4 cross-build sizes and the MISRA C:2012 findings of the controller C.

`arm-none-eabi-gcc -mcpu=cortex-m4 -mthumb -Os` on the ECU's C (controller, tables, application, E2E),
sizes by `arm-none-eabi-size`; `cppcheck --addon=misra` (the rules its addon
implements) with the findings counted by rule.
"""

from __future__ import annotations

import collections
import re
import subprocess
from pathlib import Path
from typing import NamedTuple

from dbc.cbuild import STRICT_FLAGS, BuildError, tool

ARM_FLAGS = ("-mcpu=cortex-m4", "-mthumb", "-Os")
# the application (controller, tables, receive/transmit, E2E, the XCP slave, ISO-TP, the UDS server and the DTC
# memory) and the PIL target's scheduler and CAN port; not cantools' generated code, nor the reset code and
# semihosting calls, which are register and ABI level by nature
CHECKED = ("vcu.c", "gamma_tables.c", "ecu.c", "ecu_xcp.c", "ecu_uds.c", "cal_map.c", "diag_tables.c", "seed_key.c",
           "crc32.c", "xcp.c", "xcp_cal.c", "xcp_daq.c", "isotp.c", "uds.c", "uds_dtc.c", "dtc.c", "e2e_p01.c",
           "aes128.c", "cmac.c", "secoc.c", "main.c", "can_port_semihost.c", "nv_port_semihost.c")  # fmt: skip
# generated headers whose macros are an API, most unused (rule 2.5 not applied): cantools' and the diagnostics'
GENERATED_API = ("shuttle_wire.h", "diag_tables.h")


class ObjectSize(NamedTuple):
    name: str
    text: int
    data: int
    bss: int


def _tool(name: str) -> str:
    return tool(name, "cppcheck" if name == "cppcheck" else "gcc-arm-none-eabi")


def _run(cmd: list[str]) -> str:
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise BuildError(f"{' '.join(cmd)} failed:\n" + "\n".join(proc.stderr.splitlines()[:20]))
    return proc.stdout + proc.stderr


def arm_sizes(sources: list[Path]) -> list[ObjectSize]:
    """Cross-compile each source to an object file beside it and size it."""
    gcc, size = _tool("arm-none-eabi-gcc"), _tool("arm-none-eabi-size")
    sizes = []
    for source in sources:
        obj = source.with_suffix(".o")
        _run([gcc, *STRICT_FLAGS, *ARM_FLAGS, "-c", "-o", str(obj), str(source)])
        text, data, bss = (int(x) for x in _run([size, str(obj)]).splitlines()[1].split()[:3])
        sizes.append(ObjectSize(source.name, text, data, bss))
    return sizes


def misra_findings(sources: list[Path]) -> dict[str, list[str]]:
    """Rule -> ['file:line', ...] from cppcheck with its misra addon (empty when clean)."""
    cppcheck = _tool("cppcheck")
    report = _run(
        [cppcheck, "--addon=misra", "--std=c99", "--enable=warning,style,portability", "-q",
         "--error-exitcode=0", "--template={file}:{line}:{id}",
         *(f"--suppress=misra-c2012-2.5:*/{header}" for header in GENERATED_API),
         *map(str, sources)]
    )  # fmt: skip
    found = collections.defaultdict(list)
    for file, line, rule in re.findall(r"^(\S+?):(\d+):(\S+)$", report, flags=re.MULTILINE):
        found[rule].append(f"{Path(file).name}:{line}")
    return dict(found)
