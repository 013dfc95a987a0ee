"""XCP round trip (run on demand, not in CI): `python -m bench.bench_xcp [--requests N]`.

pyxcp's SHORT_UPLOAD of 4 bytes against the ECU's XCP slave (firmware_model/c/xcp/, in the tests' application,
tests/xcp_slave.py) on python-can's virtual bus: the time from the request to its answer in pyxcp, median and
p99 over N requests, beside a bare python-can ping-pong on the same bus (what the bus and the threads cost
without XCP), in this one run. The slave on the host C and on the PIL inside the ECU is the next step of the XCP
work.
"""

from __future__ import annotations

import argparse
import tempfile
import threading
import time
from pathlib import Path

import can
import numpy as np
from pyxcp.master import Master

from tests.xcp_slave import CMD_ID, MEAS, RES_ID, Slave, build, config


def _ping_pong(n: int) -> list[float]:
    """A bare echo node on the virtual bus: python-can and one thread hand-off each way, no XCP."""
    echo = can.Bus(interface="virtual", channel="bench-echo")
    client = can.Bus(interface="virtual", channel="bench-echo")
    stop = threading.Event()

    def serve() -> None:
        while not stop.is_set():
            msg = echo.recv(0.05)
            if msg is not None:
                echo.send(can.Message(arbitration_id=RES_ID, data=msg.data, is_extended_id=False))

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    out = []
    for _ in range(n):
        start = time.perf_counter()
        client.send(can.Message(arbitration_id=CMD_ID, data=bytes(8), is_extended_id=False))
        client.recv(1.0)
        out.append(time.perf_counter() - start)
    stop.set()
    thread.join()
    echo.shutdown()
    client.shutdown()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--requests", type=int, default=2000)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        slave = Slave(build(Path(tmp) / "libxcp_bench.so"), "bench-xcp")
        bus = can.Bus(interface="virtual", channel="bench-xcp")
        uploads = []
        with Master("can", config=config(), policy=None, transport_layer_interface=bus) as xcp:
            xcp.connect()
            for _ in range(args.requests):
                start = time.perf_counter()
                xcp.shortUpload(4, MEAS)
                uploads.append(time.perf_counter() - start)
            xcp.disconnect()
        bus.shutdown()
        slave.close()
    bare = _ping_pong(args.requests)
    for name, samples in (("SHORT_UPLOAD through pyxcp", uploads), ("bare python-can ping-pong", bare)):
        median, p99 = (float(np.percentile(samples, q)) * 1e3 for q in (50, 99))
        print(f"{name:28s} median {median:.3f} ms, p99 {p99:.3f} ms over {len(samples)} requests")


if __name__ == "__main__":
    main()
