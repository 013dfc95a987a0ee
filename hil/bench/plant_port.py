"""The plant's side of the wire: what its nodes (driver, BMS, inverters) send and do with what they hear.

Each step the port sends DRIVER_DEMAND, BMS_STATUS, BMS_LIMITS (every 10th
step) and the INV_xx_STATUS of each inverter it has, takes the VCU's commands through the same
receive path as the firmware's, and applies them as the inverters would: a
command with enable 0 or mode OFF gives 0 Nm, and an inverter without a valid
command for more than 3 steps goes to 0 Nm on its own.  The plant models one
front and one rear motor (no yaw): the front takes the mean of FL and FR, the
rear of RL and RR.  With one motor per axle the axle's motor is FL's and RL's
(`firmware_model.calib.has_motor`): FR and RR send nothing, their commands are
not applied.
"""

from __future__ import annotations

import can

from dbc.scaling import UNIT, Scales
from firmware_model.calib import has_motor
from firmware_model.config import CMD_OFF
from firmware_model.secoc_port import SECURED_IDS, FdBus
from firmware_model.tx_map import COMMAND_IDS, STATUS_ID
from firmware_model.wire_layout import BMS_LIMITS, BMS_STATUS, DRIVER_DEMAND
from firmware_model.wire_rx import WireReceiver
from hil.bench import plant_signals as signals
from hil.bench.buslog import FrameSink
from hil.bench.clock import START, TICK, TICK_ACK
from hil.bench.frames import Transmitter, accept_only, frame
from hil.bench.timing import Timing
from plant.allocation import Allocation, applied
from plant.battery import BatteryModel
from plant.params import Params
from plant.simulate import StepRequest

COMMAND_TIMEOUT_STEPS = 3
PLANT_SENDERS = ("DRIVER", "BMS", "INV_FL", "INV_FR", "INV_RL", "INV_RR")  # the secured messages' senders here


TICK_ID = TICK_ACK.frame_id
VCU_IDS = (*COMMAND_IDS, STATUS_ID, TICK_ID)


class Inverters:
    """What the inverters do with the commands they last received."""

    def __init__(self, setpoint_nm_per_raw: float) -> None:
        self.nm_per_raw = setpoint_nm_per_raw
        self.setpoint_nm = [0.0, 0.0, 0.0, 0.0]
        self.age = [COMMAND_TIMEOUT_STEPS + 1] * 4
        self.enabled = [False] * 4

    def command(self, wheel: int, raw: list[int]) -> None:
        _, _, enable, mode, setpoint = raw
        self.enabled[wheel] = enable == 1 and mode != CMD_OFF
        self.setpoint_nm[wheel] = setpoint * self.nm_per_raw if self.enabled[wheel] else 0.0
        self.age[wheel] = 0

    def torques_nm(self) -> list[float]:
        out = []
        for w in range(4):
            timed_out = self.age[w] > COMMAND_TIMEOUT_STEPS
            out.append(0.0 if timed_out else self.setpoint_nm[w])
            self.age[w] += 1
        return out


class PlantPort:
    """The plant's frames on one bus: sent, received and counted (`timing`), logged; the inverters' commands."""

    def __init__(
        self,
        bus: can.BusABC,
        params: Params,
        log: FrameSink | None = None,
        scales: Scales = UNIT,
        fd: FdBus | None = None,
    ) -> None:
        """`scales`: the vehicle's wire (`plant.wire_fit.scales`); `fd`: the CAN FD bus (SecOC with its keys)."""
        self.bus = bus
        self.hears = accept_only(bus, VCU_IDS)  # the VCU's messages and the lockstep acknowledgement
        self.driveline = params.driveline
        self.bms = BatteryModel(params.battery)
        self.log = log
        self.tx_driver, self.tx_bms, self.tx_limits = (Transmitter(m) for m in (DRIVER_DEMAND, BMS_STATUS, BMS_LIMITS))
        self.signals = signals.PlantSignals(scales)
        self.wheels = [w for w in range(4) if has_motor(params.driveline.motors_per_axle, w)]
        self.inverter_tx = [(w, Transmitter(signals.INVERTERS[w])) for w in self.wheels]
        self.tick_tx = Transmitter(TICK)
        self.fd = fd.port(PLANT_SENDERS) if fd is not None else None
        self.rx = WireReceiver(fd=self.fd)
        self.inverters = Inverters(self.signals.setpoint_nm)
        self.gamma = 0.5
        self.strategy = -1  # Vcu_Strategy as last reported
        self.vcu_mode = -1  # Vcu_Mode as last reported
        self.timing = Timing()
        self.t_s = 0.0  # time stamped on frames: simulated (lockstep) or monotonic since start (real time)

    def __getstate__(self) -> dict:
        """Everything but the bus and the log (a snapshot, `hil.bench.snapshot`; `attach` gives them back)."""
        return {k: v for k, v in self.__dict__.items() if k not in ("bus", "log")}

    def attach(self, bus: can.BusABC, log: FrameSink | None = None) -> None:
        """A restored port on its bus (the acceptance filter set as a new port sets it) and log."""
        self.bus, self.log = bus, log
        self.hears = accept_only(bus, VCU_IDS)

    def send(self, msg: can.Message) -> None:
        fid = msg.arbitration_id
        if self.fd is not None and fid in SECURED_IDS:
            msg = frame(fid, self.fd.protect(fid, msg.data), fd=True, brs=True)
        self.bus.send(msg)
        self.timing.sent += 1
        self.timing.arrived(msg.arbitration_id, self.t_s)
        if self.log is not None:
            self.log.write(msg, self.t_s, is_rx=False)

    def publish(self, r: StepRequest) -> None:
        """The plant's frames of step r: driver, BMS (limits every 10th step), the inverters present."""
        send, plant = self.send, self.signals
        if self.fd is not None:
            self.fd.step()
        send(self.tx_driver.frame(plant.driver(r.demand_nm)))
        send(self.tx_bms.frame(plant.bms_status(r.battery)))
        if r.k % signals.LIMITS_EVERY == 0:
            send(self.tx_limits.frame(plant.bms_limits(self.bms, r.battery.soc)))
        enabled, inverter = self.inverters.enabled, plant.inverter
        for w, tx in self.inverter_tx:
            axle = w >> 1  # FL, FR front; RL, RR rear
            send(tx.frame(inverter(enabled[w], r.speed_rpm, r.actual_nm[axle], r.dc_current_a[axle])))

    def received(self, msg: can.Message) -> int | None:
        """File one frame from the VCU; the tick number if it was HIL_TICK_ACK."""
        fid = msg.arbitration_id
        if fid not in self.hears or msg.is_extended_id:
            self.timing.foreign += 1
            return None  # not ours: an acceptance filter drops it
        got = self.rx.receive(fid, msg.data)
        if got is not None and fid == TICK_ID and got[1][2] == START:
            return START  # the start handshake: its repeats depend on wall time, so neither logged nor counted
        timing = self.timing
        timing.received += 1
        if self.log is not None:
            self.log.write(msg, self.t_s, is_rx=True)
        if got is None:
            why = self.rx.last_rejection.name.lower()
            timing.rejected[why] = timing.rejected.get(why, 0) + 1
            return None
        raw = got[1]
        timing.arrived(fid, self.t_s)
        if fid in COMMAND_IDS:
            self.inverters.command(fid - COMMAND_IDS[0], raw)
        elif fid == STATUS_ID:
            self.vcu_mode, self.strategy, self.gamma = raw[2], raw[3], raw[4] * signals.GAMMA_PER_RAW
        elif fid == TICK_ID:
            return raw[2]
        return None

    def allocation(self, r: StepRequest) -> Allocation | None:
        """What the inverters' torques make of step r's demand (None while standing: the loop needs nothing)."""
        if r.live is None:
            return None
        t = self.inverters.torques_nm()
        if len(self.wheels) == 2:  # one motor per axle, FL's and RL's
            return applied(t[0], t[2], self.gamma, r.demand_nm, self.driveline)
        return applied(0.5 * (t[0] + t[1]), 0.5 * (t[2] + t[3]), self.gamma, r.demand_nm, self.driveline)
