"""A workshop tester for the tests: udsoncan's Client over can-isotp on a python-can bus, configured from the
documentation (docs/design/diagnostics.md), not from the project's tables: the IDs, the data identifiers' codecs,
the snapshot's layout and the seed-and-key algorithm as the docs give them."""

from __future__ import annotations

import contextlib
import struct

import can
import isotp
import udsoncan
from udsoncan.client import Client
from udsoncan.connections import PythonIsoTpConnection

from tests.xcp_slave import key_of as xcp_key_of

FUNCTIONAL, REQUEST, RESPONSE = 0x7DF, 0x7E0, 0x7E8
SECRET = 0x5544_5331  # SecurityAccess level 1, as the docs give it


def key_of(seed: int, secret: int = SECRET) -> int:
    """The documented key function, as the XCP tests write it from the docs (one for both ports)."""
    return xcp_key_of(seed, secret)


def security_algo(level: int, seed: bytes, params=None) -> bytes:
    return key_of(int.from_bytes(seed, "big")).to_bytes(4, "big")


class Words(udsoncan.DidCodec):
    """n big-endian words of a struct type, int32 unless told (one: the int, else a tuple)."""

    def __init__(self, n: int, kind: str = "i") -> None:
        self.format = f">{n}{kind}"
        self.n = n

    def encode(self, value) -> bytes:
        return struct.pack(self.format, *((value,) if self.n == 1 else value))

    def decode(self, payload: bytes):
        words = struct.unpack(self.format, payload)
        return words[0] if self.n == 1 else words

    def __len__(self) -> int:
        return struct.calcsize(self.format)


DIDS = {
    0xF189: udsoncan.AsciiCodec(32), 0xF182: udsoncan.AsciiCodec(32), 0xF197: udsoncan.AsciiCodec(32),
    0x0100: Words(1), 0x0101: Words(4), 0x0102: Words(1), 0x0103: Words(1), 0x0104: Words(1),
    0x0105: Words(1, "B"), 0x0106: Words(1, "B"),
}  # fmt: skip
SNAPSHOT_DIDS = (0x0100, 0x0101, 0x0102, 0x0103, 0x0104, 0x0105)


def config(**extra) -> dict:
    c = dict(udsoncan.configs.default_client_config)
    c.update(data_identifiers=DIDS, security_algo=security_algo, extended_data_size=1, request_timeout=5.0,
             p2_timeout=2.0, **extra)  # fmt: skip
    return c


def stack(bus: can.BusABC, txid: int = REQUEST, **params) -> isotp.CanStack:
    p = {"tx_padding": 0xCC, "blocking_send": False, **params}
    return isotp.CanStack(bus, address=isotp.Address(isotp.AddressingMode.Normal_11bits, txid=txid, rxid=RESPONSE),
                          params=p)  # fmt: skip


@contextlib.contextmanager
def open_tester(bus: can.BusABC, txid: int = REQUEST, **params):
    """(client, connection) on `bus`; the connection also takes raw requests (`send`, `wait_frame`)."""
    conn = PythonIsoTpConnection(stack(bus, txid, **params))
    with Client(conn, config=config()) as client:
        yield client, conn


def raw(conn: PythonIsoTpConnection, request: bytes, timeout_s: float = 2.0) -> bytes | None:
    """One request's response bytes, or None if the ECU stays silent."""
    conn.empty_rxqueue()
    conn.send(request)
    return conn.wait_frame(timeout=timeout_s)
