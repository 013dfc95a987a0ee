"""The VCU's transmit side: a step's `Outputs` -> raw payloads of its messages (CRC and counter excluded).

Payloads are in each layout's signal order after CRC and counter, ready for
the message's generated packer (`firmware_model.wire_codec`) with its alive counter.
"""

from __future__ import annotations

from firmware_model.io import Outputs
from firmware_model.wire_layout import VCU_STATUS, VCU_TRQ_CMD_FL

COMMAND_IDS = tuple(VCU_TRQ_CMD_FL.frame_id + w for w in range(4))
STATUS_ID = VCU_STATUS.frame_id


def command_payload(out: Outputs, wheel: int) -> list[int]:
    """TrqCmd_Enable, TrqCmd_Mode, TrqCmd_Setpoint."""
    return [out.enable, out.cmd_mode, out.setpoint[wheel]]


def status_payload(out: Outputs) -> list[int]:
    """Vcu_Mode, Vcu_Strategy, Vcu_Gamma, Vcu_FaultFlags, Vcu_VdcUsed."""
    return [out.vcu_mode, out.strategy, out.gamma, out.fault_flags, out.vdc_used]
