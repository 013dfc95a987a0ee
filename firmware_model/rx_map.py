"""The VCU's mailbox: accepted frames -> the step's `Inputs` (raw values and fresh bits).

`firmware_model.wire_rx.WireReceiver` judges a frame (ID, length, E2E, ranges);
`Mailbox.put` files the raw signals of an accepted one into the inputs of the
next step and sets its fresh bit; rejections of the step become `rx_errors`.
`take` hands the inputs to the step and `clear` then resets the fresh bits and errors.
"""

from __future__ import annotations

from firmware_model.config import RX_BMS, RX_DRIVER, RX_INV0, RX_LIMITS, RXERR_AUTH, RXERR_COUNTER, RXERR_CRC
from firmware_model.io import Inputs
from firmware_model.layout import MessageLayout
from firmware_model.wire_layout import BMS_LIMITS, BMS_STATUS, DRIVER_DEMAND, INV_FL_STATUS
from firmware_model.wire_rx import Rejection, WireReceiver

INVERTER_IDS = tuple(INV_FL_STATUS.frame_id + w for w in range(4))
_INV_FIRST, _INV_LAST = INVERTER_IDS[0], INVERTER_IDS[-1]
_ERRORS = {Rejection.BAD_CRC: RXERR_CRC, Rejection.COUNTER_REPEAT: RXERR_COUNTER, Rejection.COUNTER_JUMP: RXERR_COUNTER,
           Rejection.AUTHENTICATION: RXERR_AUTH}  # fmt: skip


class Mailbox:
    def __init__(self, receiver: WireReceiver | None = None) -> None:
        self.receiver = receiver or WireReceiver()
        self.inputs = Inputs()

    def frame(
        self, frame_id: int, data: bytes | bytearray, extended: bool = False
    ) -> tuple[MessageLayout, list[int]] | None:
        """Judge and file one received frame; returns its layout and raw values when accepted."""
        got = self.receiver.receive(frame_id, data, extended)
        if got is None:
            self.inputs.rx_errors |= _ERRORS.get(self.receiver.last_rejection, 0)
            return None
        self.put(*got)
        return got

    def put(self, layout: MessageLayout, raw: list[int]) -> None:
        inp = self.inputs
        fid = layout.frame_id
        if _INV_FIRST <= fid <= _INV_LAST:  # the most frequent: four of the seven frames of a step
            w = fid - _INV_FIRST
            _, _, inp.inv_state[w], inp.inv_derate[w], inp.inv_speed[w], inp.inv_torque[w], inp.inv_current[w] = raw
            inp.rx_fresh |= 1 << (RX_INV0 + w)
        elif fid == DRIVER_DEMAND.frame_id:
            _, _, inp.drv_mode, inp.drv_ready, inp.drv_torque, inp.drv_brake = raw
            inp.rx_fresh |= 1 << RX_DRIVER
        elif fid == BMS_STATUS.frame_id:
            _, _, ov, uv, oc, ot, inp.bms_voltage, inp.bms_current, inp.bms_soc = raw
            inp.bms_faults = ov | uv << 1 | oc << 2 | ot << 3
            inp.rx_fresh |= 1 << RX_BMS
        elif fid == BMS_LIMITS.frame_id:
            _, _, inp.lim_discharge_power, inp.lim_charge_power, inp.lim_discharge_current, inp.lim_charge_current = raw
            inp.rx_fresh |= 1 << RX_LIMITS

    def take(self) -> Inputs:
        """The inputs of this step, to be handed to the VCU's step before `clear` (the step copies what it keeps)."""
        return self.inputs

    def clear(self) -> None:
        """After the step: the next one starts with no fresh bit and no error (values are held)."""
        self.inputs.rx_fresh = 0
        self.inputs.rx_errors = 0
