"""The VCU's transmit side: a step's `Outputs` -> raw payloads of its messages (CRC and counter excluded).

Payloads are in each layout's signal order after CRC and counter, ready for
the message's generated packer (`firmware_model.wire_codec`) with its alive counter.
"""

from __future__ import annotations

from firmware_model.config import CMD_OFF, N_FAULT_FLAGS
from firmware_model.io import Outputs
from firmware_model.wire_layout import VCU_STATUS, VCU_TRQ_CMD_FL

COMMAND_IDS = tuple(VCU_TRQ_CMD_FL.frame_id + w for w in range(4))
STATUS_ID = VCU_STATUS.frame_id


def command_payload(out: Outputs, wheel: int, has_motor: bool) -> list[int]:
    """TrqCmd_Enable, TrqCmd_Mode, TrqCmd_Setpoint; OFF and 0 Nm to a wheel without a motor (the wire is one
    layout for every vehicle: its message still goes out)."""
    if not has_motor:
        return [0, CMD_OFF, 0]
    return [out.enable, out.cmd_mode, out.setpoint[wheel]]


def status_payload(out: Outputs) -> list[int]:
    """Vcu_Mode, Vcu_Strategy, Vcu_Gamma, the fault word's bits one signal each (Vcu_FltDriverStale ...
    Vcu_FltVdcImplausible), Vcu_VdcUsed."""
    flags = [(out.fault_flags >> bit) & 1 for bit in range(N_FAULT_FLAGS)]
    return [out.vcu_mode, out.strategy, out.gamma, *flags, out.vdc_used]


def fault_word(status_raw: list[int]) -> int:
    """The fault word of an unpacked VCU_STATUS (CRC, counter, then `status_payload`'s order): bit b from the
    b-th Vcu_Flt* signal."""
    return sum(bit << b for b, bit in enumerate(status_raw[5 : 5 + N_FAULT_FLAGS]))
