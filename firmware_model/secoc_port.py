"""A node's side of the CAN FD bus: the secured messages it sends become 20-byte frames (`firmware_model.secoc`),
those it hears are checked and cut back to their classical bytes. The Python twin of ecu.c's FD receive and
transmit paths; the plant's nodes use it too.

With keys, every secured frame is authenticated (SecOC); without (`keys=None`, the FD bus without SecOC) the
freshness and authenticator fields are sent as zeros and not checked: any node can forge such a frame.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping
from typing import NamedTuple

from firmware_model import secoc
from firmware_model.secoc import Verdict
from firmware_model.wire_layout import MESSAGES

SECURED_IDS = frozenset(fid for fid, m in MESSAGES.items() if m.secoc_data_id)


class FdBus(NamedTuple):
    """A node on the CAN FD bus: with SecOC when `keys` (sender -> key) are given."""

    keys: Mapping[str, bytes] | None = None

    def port(self, sends: Collection[str]) -> SecocPort:
        return SecocPort(self.keys, sends)

    @property
    def ecu_bus(self) -> int:
        """The ECU's ecu_bus_t for this bus: 1 CAN FD, 2 CAN FD with SecOC."""
        return 1 if self.keys is None else 2

    def key_bytes(self, senders: Collection[str]) -> bytes:
        """The keys as the ECU takes them (ecu_set_bus): each sender's 16 bytes in `senders`' order (none without)."""
        return b"" if self.keys is None else b"".join(self.keys[s] for s in senders)


class SecocPort:
    def __init__(
        self, keys: Mapping[str, bytes] | None, sends: Collection[str], keys_by_id: Mapping[int, bytes] | None = None
    ) -> None:
        """`keys`: sender -> key (`hil.bench.secoc_keys`), or None for no SecOC. `sends`: the DBC nodes whose
        secured messages this node sends; it checks the others. `keys_by_id`: a message's key where the node's
        is not its sender's (a node holding a wrong key)."""
        self.keys = keys
        self.senders: dict[int, secoc.Sender] = {}
        self.receivers: dict[int, secoc.Receiver] = {}
        self.verdicts = [0] * len(Verdict)
        if keys is None:
            return
        for fid in sorted(SECURED_IDS):
            m = MESSAGES[fid]
            key = (keys_by_id or {}).get(fid, keys[m.sender])
            if m.sender in sends:
                self.senders[fid] = secoc.Sender(key, m.secoc_data_id)
            else:
                self.receivers[fid] = secoc.Receiver(key, m.secoc_data_id)

    def protect(self, frame_id: int, pdu: bytes) -> bytes | None:
        """The frame to send for a message's classical bytes: a secured message's 20 bytes (SecOC's fields zero
        without its key or once its freshness value is exhausted: receivers with SecOC refuse it), any other
        message's bytes as they are."""
        if frame_id not in SECURED_IDS:
            return pdu
        sender = self.senders.get(frame_id)
        frame = sender.protect(pdu) if sender is not None else None
        return frame if frame is not None else secoc.unauthenticated(pdu)

    def check(self, frame_id: int, data: bytes) -> Verdict:
        """A secured frame of the right length: its verdict (AUTHENTIC without keys: nothing is checked)."""
        receiver = self.receivers.get(frame_id)
        if receiver is None:
            verdict = Verdict.AUTHENTIC if self.keys is None else Verdict.MAC_FAILED  # a message the node sends
        else:
            verdict = receiver.verify(data)
        self.verdicts[verdict] += 1
        return verdict

    def step(self) -> None:
        """One step of the node: every receiver's window grows by one."""
        for receiver in self.receivers.values():
            receiver.step()
