"""A calibration tool on a live run over kernel SocketCAN: pyxcp (in this process) on vcan0 with the generated
A2L, `shuttle-hil ecu --controller pil` (the Cortex-M4 firmware in QEMU) and `shuttle-hil plant` as two more
processes, candump recording the wire. The tool identifies the ECU by the A2L, reads γ cells by their A2L
addresses, downloads new ones (and a slower ramp, so that the page tells whatever cells the run reads next)
and switches the ECU to its working page mid-run, and records a DAQ list; the
ECU's commands then are the Python model's with that page from the first tick after the switch, and the DAQ
samples are the bus's. Runs in the guest (`shuttle-hil vcan-guest -- python -m pytest -m socketcan ...`)."""

from __future__ import annotations

import contextlib
import logging
import os
import socket
import struct
import subprocess
import time

import can
import numpy as np
import pytest
from pyxcp.daq_stim import DaqList
from pyxcp.master import Master
from pyxcp.types import XcpTimeoutError

from dbc import transport_ids
from firmware_model import cal_page, ecu_map
from firmware_model.calibration import CALIBRATION
from firmware_model.tx_map import COMMAND_IDS, STATUS_ID
from hil.bench.clock import TICK
from hil.ecu.a2l import a2l_text
from hil.ecu.xcp_master import pyxcp_config
from tests.test_socketcan import BUS, CHANNEL, PROCESS_TIMEOUT_S, _Candump, _script
from tests.test_xcp_hil import Collect, _bus_values, _read_i32, _replayed, _variable

pytestmark = pytest.mark.socketcan

SECONDS = 30.0  # of the cycle: 3000 lockstep steps, the bus drives off and stops twice
MEASURED = ("counts_steps", "out_setpoint_fl", "out_setpoint_rl", "out_enable", "out_cmd_mode", "out_vcu_mode",
            "out_strategy", "out_gamma", "out_fault_flags", "out_vdc_used", "store_bms_soc", "store_inv_speed_fl")
SO_RCVBUFFORCE = 33  # Linux: SO_RCVBUF beyond rmem_max, for root
TIMEOUT_S = 20.0  # an XCP round trip to QEMU in the emulated guest


@contextlib.contextmanager
def _quiet_fds():
    """pya2ldb's parser writes to file descriptors 1 and 2 itself: there into /dev/null, so that pytest's capture
    of them (a temporary file, which the guest's 9p /tmp cannot truncate once unlinked) stays empty."""
    saved = [os.dup(1), os.dup(2)]
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        os.dup2(null, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, null):
            os.close(fd)


def _connected(x: Master, ecu: subprocess.Popen) -> None:
    """CONNECT, retried while the ECU process starts (QEMU, the firmware, its CAN port)."""
    give_up = time.monotonic() + PROCESS_TIMEOUT_S
    while True:
        assert ecu.poll() is None, ecu.stderr.read()
        try:
            x.connect()
            return
        except XcpTimeoutError:
            assert time.monotonic() < give_up, "the ECU never answered CONNECT"


def test_pyxcp_reads_calibrates_and_measures_the_pil_ecu_over_vcan0(vcan0, can_utils, tmp_path):
    import pya2l
    from pya2l.api import inspect

    a2l_file = tmp_path / "vcu.a2l"
    a2l_file.write_text(a2l_text(CALIBRATION), encoding="latin-1")
    with _quiet_fds():
        a2l = pya2l.import_a2l(str(a2l_file), in_memory=True)
    gamma = inspect.Characteristic(a2l, "gamma_vdclink")
    f = CALIBRATION.fmt
    policy = Collect([DaqList(name="vcu", event_num=0, stim=False, enable_timestamps=True, priority=0, prescaler=1,
                              measurements=[(n, ecu_map.RAM_ADDRESS + _variable(n).offset, 0,
                                             "U32" if n.startswith("counts") else "I32") for n in MEASURED])],
                     logger=logging.getLogger("daq"))  # fmt: skip
    policy.pid_off = False
    page = bytearray(cal_page.to_bytes(CALIBRATION))
    candump = tmp_path / "candump.log"
    with _Candump(candump):
        ecu = subprocess.Popen([_script(), "ecu", *BUS, "--controller", "pil", "--strategy", "vdclink",
                                "--peer-timeout", "300"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        plant = None
        try:
            # the tool hears the slave's ID alone (the kernel filters the rest of the bus, as a tool's CAN
            # adapter does): with every frame of the run in its queue, the guest's Python fell behind and an answer
            # came later than the timeout (a CI run); the socket may hold 8 MB for the DAQ packets' bursts
            tool_bus = can.Bus(interface="socketcan", channel=CHANNEL,
                               can_filters=[{"can_id": transport_ids("XCP")[1], "can_mask": 0x7FF}])  # fmt: skip
            tool_bus.socket.setsockopt(socket.SOL_SOCKET, SO_RCVBUFFORCE, 8 << 20)
            with Master("can", config=pyxcp_config("socketcan", CHANNEL, TIMEOUT_S), policy=policy,
                        transport_layer_interface=tool_bus) as x:
                _connected(x, ecu)
                assert x.identifier(1) == inspect.Module(a2l).name
                assert x.identifier(5) == inspect.ModPar(a2l, None).epk
                cells = [0, 1234, len(CALIBRATION.gamma_vdclink) - 1]  # read by their A2L addresses
                assert [x.shortUpload(1, gamma.address + c)[0] for c in cells] == [
                    CALIBRATION.gamma_vdclink[c] for c in cells]  # fmt: skip
                x.cond_unlock("calpag")
                x.cond_unlock("daq")
                x.copyCalPage(0, 0, 0, 1)
                x.setCalPage(0x82, 0, 1)  # the tool on the working page; the ECU stays on the reference
                policy.setup()
                policy.start()
                plant = subprocess.Popen([_script(), "plant", *BUS, "--duration", str(SECONDS), "--quiet",
                                          "--peer-timeout", "300"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                         text=True)  # fmt: skip
                give_up = time.monotonic() + PROCESS_TIMEOUT_S
                while not (_read_i32(x, "store_drv_torque") > 400 and _read_i32(x, "vcu_mode") == 0
                           and _read_i32(x, "store_inv_speed_fl") > 400):  # 100 Nm at 100 rpm, in NORMAL
                    assert time.monotonic() < give_up and plant.poll() is None, "the bus never drove off"
                    time.sleep(0.1)
                speed = _read_i32(x, "store_inv_speed_fl")
                vdc = _read_i32(x, "store_bms_voltage")
                demand = _read_i32(x, "store_drv_torque")
                i, j, k = speed >> f.speed_shift, (vdc - f.vdc_origin_raw) >> f.vdc_shift, demand >> f.demand_shift
                for row in range(i, min(i + 3, f.speed_cells)):  # this speed cell and the next two: it accelerates
                    first = (row * f.vdc_cells + min(max(j, 0), f.vdc_cells - 1)) * f.demand_cells + max(k - 1, 0)
                    new = bytes(0 if g > 50 else 100 for g in CALIBRATION.gamma_vdclink[first : first + 3])
                    x.setMta(gamma.address + first)
                    x.download(new)
                    at = gamma.address - ecu_map.cal_address() + first  # the cells' offset in the page
                    page[at : at + 3] = new
                # and the ramp at a fifth: whatever cells the run goes on to read, the commands change from here
                rate = next(f for f in cal_page.layout(CALIBRATION) if f.name == "rate_per_tick")
                slower = struct.pack("<i", CALIBRATION.rate_per_tick // 5)
                x.setMta(ecu_map.cal_address() + rate.offset)
                x.download(slower)
                page[rate.offset : rate.offset + 4] = slower
                x.setCalPage(0x81, 0, 1)  # the ECU on the working page: the switch
                _, err = plant.communicate(timeout=PROCESS_TIMEOUT_S)
                assert plant.returncode == 0, err
                time.sleep(5.0)  # the last DAQ packets into pyxcp; the ECU has ended with the run, no DISCONNECT
            tool_bus.shutdown()
            ecu.communicate(timeout=PROCESS_TIMEOUT_S)
        finally:
            ecu.kill()
            if plant is not None:
                plant.kill()
    frames = list(can.LogReader(str(candump)))
    ticks = [int.from_bytes(m.data[2:6], "little") for m in frames if m.arbitration_id == TICK.frame_id]
    assert [t for t in ticks if t < 0xFFFFFFFE] == list(range(int(SECONDS * 100))), "candump lost frames"
    switch = next(n for n, m in enumerate(frames)  # SET_CAL_PAGE(ECU, segment 0, page 1)
                  if m.arbitration_id == 0x6E0 and bytes(m.data[:4]) == b"\xeb\x81\x00\x01")
    tick = next(int.from_bytes(m.data[2:6], "little") for m in frames[switch:] if m.arbitration_id == TICK.frame_id)
    recorded = [(m.arbitration_id, bytes(m.data)) for m in frames if m.arbitration_id in (*COMMAND_IDS, STATUS_ID)]
    assert recorded == _replayed(frames, (tick, bytes(page)))
    assert recorded != _replayed(frames, None), "the working page changed nothing"
    headers = [name for name, _ in policy.daq_lists[0].headers]
    rows = [dict(zip(headers, payload, strict=True)) for _, payload in policy.rows]
    steps = np.array([r["counts_steps"] for r in rows])
    status, _ = _bus_values(candump)
    sampled = [int.from_bytes(m.data[1:5], "little") for m in frames  # each sample's first ODT (PID 0; answers
               if m.arbitration_id == 0x6E1 and m.data[0] == 0]  # are 0xFF, 0xFE): its timestamp, the event count
    # every step's sample on the wire, once: the ECU lost none
    assert sampled == list(range(sampled[0], sampled[0] + len(sampled))) and len(sampled) >= len(status) - 1
    # and the tool decoded each of them, once
    assert np.array_equal(steps, np.arange(steps[0], steps[0] + len(steps))) and len(rows) >= len(sampled) - 1, (
        len(rows), len(sampled))  # fmt: skip
    for r in rows:
        s = status[r["counts_steps"] - 1]
        assert (r["out_vcu_mode"], r["out_strategy"], r["out_gamma"], r["out_vdc_used"], r["out_fault_flags"]) == s
