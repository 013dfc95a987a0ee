"""The campaign's attacks: a hostile node on the bus (a compromised telematics unit, a device on the diagnostic
port) that knows the DBC, E2E's CRC and data IDs and hears every frame, but holds no SecOC key.

- `forged_demand`: DRIVER_DEMAND at full traction demand, its E2E counter the next one after the last on the
  bus and its CRC right; on the FD bus its freshness value the next one and its authenticator 8 random bytes;
- `forged_limit`: BMS_LIMITS with the discharge power limit at its top (200 kW), forged the same way;
- `replay`: the target's frame of `REPLAY_AGE_STEPS` steps ago, as it was (an authentic frame, old freshness;
  its E2E counter is the one due next: 149 = -1 mod 15);
- `freshness_jump`: the forged demand with its freshness value `JUMP` ahead, past the receiver's window;
- `flood`: ID 0x000 on the bus at `load` of its capacity (a denial of service: `babbling` by the attacker);
- `wrong_key`: not an attacker but a misconfigured node: the target inverter holds a wrong key, so its frames
  carry authenticators the VCU cannot verify and the VCU's commands to it fail its check (modelled on the wire:
  its frames and the commands it receives made with the wrong key). Without SecOC it changes nothing.

Each sends its frames once a step, after the plant's (before HIL_TICK), for the fault's steps.
"""

from __future__ import annotations

import random
from collections import defaultdict, deque

import can

from firmware_model import secoc
from firmware_model.secoc_port import SECURED_IDS
from firmware_model.wire_codec import CODECS
from firmware_model.wire_layout import BMS_LIMITS, DRIVER_DEMAND, MESSAGES

ATTACKS = ("forged_demand", "forged_limit", "replay", "freshness_jump", "flood", "wrong_key")
FORGERIES = ("forged_demand", "forged_limit", "freshness_jump")
REPLAY_AGE_STEPS = 149  # 10 cycles of the E2E counter less one: the replayed counter is the one due next
JUMP = 1000  # freshness_jump: the carried value this far ahead (a window is 16 plus the steps of silence)
WRONG_KEY = bytes(16)
_DEMAND, _LIMITS = DRIVER_DEMAND.frame_id, BMS_LIMITS.frame_id


def _full_demand(payload: list[int]) -> list[int]:
    """DRIVE, ready, the top torque demand, no brake."""
    return [1, 1, DRIVER_DEMAND.signals[4].raw_max, 0]


def _top_discharge(payload: list[int]) -> list[int]:
    return [BMS_LIMITS.signals[2].raw_max, *payload[1:]]


class Attacker:
    """What the hostile node has heard (the frames both nodes send) and what it sends."""

    def __init__(self, rng: random.Random) -> None:
        self.rng = rng
        self.last: dict[int, can.Message] = {}  # each message's last frame on the bus
        self.counter: dict[int, int] = {}  # its E2E counter last on the bus (the genuine sender's or a forgery's)
        # each message's frames of the last REPLAY_AGE_STEPS steps and this one's (one a step)
        self.history: dict[int, deque[can.Message]] = defaultdict(lambda: deque(maxlen=REPLAY_AGE_STEPS + 1))

    def hear(self, msg: can.Message) -> None:
        """A frame a node sent (its own the attacker keeps apart: `_forged` follows their counter)."""
        fid, data = msg.arbitration_id, bytes(msg.data)
        if fid not in MESSAGES or len(data) < 2:
            return
        self.last[fid], self.counter[fid] = msg, data[1] & 0x0F
        self.history[fid].append(msg)

    def frames(self, kind: str, target_id: int) -> list[can.Message]:
        """The attack's frames of one step."""
        if kind == "forged_demand":
            return self._forged(_DEMAND, _full_demand, 1)
        if kind == "forged_limit":
            return self._forged(_LIMITS, _top_discharge, 1)
        if kind == "freshness_jump":
            return self._forged(_DEMAND, _full_demand, JUMP)
        if kind == "replay":
            old = self.history[target_id]
            return [old[0]] if len(old) == REPLAY_AGE_STEPS + 1 else []
        return []

    def _forged(self, fid: int, change, ahead: int) -> list[can.Message]:
        last = self.last.get(fid)
        layout = MESSAGES[fid]
        raw = CODECS[fid].unpack(bytes(last.data)[: layout.dlc]) if last is not None else None
        if raw is None:
            return []
        counter = (self.counter[fid] + 1) % 15
        self.counter[fid] = counter
        pdu = bytes(CODECS[fid].pack(counter, *change(raw[2:])))
        if not last.is_fd:
            return [can.Message(arbitration_id=fid, data=pdu, is_extended_id=False)]
        fv = (secoc.carried(bytes(last.data)) + ahead) % secoc.CARRIED
        tail = secoc.FRAME_BYTES - secoc.MAC_OFFSET - secoc.MAC_BYTES
        data = pdu.ljust(secoc.PDU_BYTES, b"\0") + fv.to_bytes(2, "little") + self.rng.randbytes(8) + bytes(tail)
        return [can.Message(arbitration_id=fid, data=data, is_extended_id=False, is_fd=True, bitrate_switch=True)]


def wrong_key_frame(msg: can.Message, tracked_fv: int) -> can.Message:
    """A secured frame as a node with the wrong key makes it (or checks it): the same bytes and freshness value,
    the authenticator made with `WRONG_KEY`."""
    fid = msg.arbitration_id
    if fid not in SECURED_IDS or not msg.is_fd or len(msg.data) != secoc.FRAME_BYTES:
        return msg
    layout = MESSAGES[fid]
    data = secoc.Sender(WRONG_KEY, layout.secoc_data_id).frame_at(bytes(msg.data)[: secoc.PDU_BYTES], tracked_fv)
    return can.Message(timestamp=msg.timestamp, arbitration_id=fid, data=data, is_extended_id=False, is_fd=True,
                       bitrate_switch=True)  # fmt: skip
