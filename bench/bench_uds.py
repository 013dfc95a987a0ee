"""UDS round trip (run on demand, not in CI): `python -m bench.bench_uds [--requests N]`.

udsoncan's Client over can-isotp on python-can's virtual bus, the time from a request to its parsed answer,
median and p99 over N requests, in one run, against the host C ECU and the Cortex-M4 firmware in QEMU as
lockstep bus nodes idle between steps (as tests/ecu_node.py runs them): ReadDataByIdentifier of one 4-byte DID
(a single frame each way), of the three 32-byte identification DIDs (a first frame, flow control, 14
consecutive frames: 103 bytes) and ReadDTCInformation 0x02 with mask 0xFF at power on, when every DTC is listed
(status 0x50: 63 bytes, nine frames).
"""

from __future__ import annotations

import argparse
import shutil
import time
from collections.abc import Callable

import can
import numpy as np

from firmware_model.calibration import CALIBRATION
from tests.ecu_node import Ecu
from tests.uds_tester import open_tester

REQUESTS: dict[str, Callable] = {
    "ReadDataByIdentifier 0x0102 (SOC)": lambda c: c.read_data_by_identifier([0x0102]),
    "ReadDataByIdentifier F189 F182 F197": lambda c: c.read_data_by_identifier([0xF189, 0xF182, 0xF197]),
    "ReadDTCInformation 02, 15 DTCs": lambda c: c.get_dtc_by_status_mask(0xFF),
}


def _round_trips(ecu: Ecu, channel: str, n: int) -> dict[str, list[float]]:
    bus = can.Bus(interface="virtual", channel=channel)
    out: dict[str, list[float]] = {}
    try:
        with open_tester(bus) as (client, _):
            for name, call in REQUESTS.items():
                samples = []
                for _ in range(n):
                    start = time.perf_counter()
                    call(client)
                    samples.append(time.perf_counter() - start)
                out[name] = samples
    finally:
        ecu.close()
        bus.shutdown()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--requests", type=int, default=500)
    args = ap.parse_args()
    from hil.ecu.host_c import cached_library

    results = {"host C": _round_trips(Ecu(cached_library(CALIBRATION), "bench-uds-c"), "bench-uds-c", args.requests)}
    if shutil.which("qemu-system-arm") and shutil.which("arm-none-eabi-gcc"):
        from hil.ecu.pil import PilVcu
        from hil.ecu.target_build import build_firmware

        logic = PilVcu(build_firmware(CALIBRATION), 2).node_logic()
        results["PIL (QEMU)"] = _round_trips(Ecu(logic, "bench-uds-pil"), "bench-uds-pil", args.requests)
    for ecu, by_request in results.items():
        for name, samples in by_request.items():
            median, p99 = (float(np.percentile(samples, q)) * 1e3 for q in (50, 99))
            print(f"{ecu:10s} {name:38s} median {median:.3f} ms, p99 {p99:.3f} ms over {len(samples)}")


if __name__ == "__main__":
    main()
