"""A small workshop tester: udsoncan's Client configured from a diagnostic description (`diag_description`),
over can-isotp on a python-can bus or over the Linux kernel's ISO-TP sockets (socketcan)."""

from __future__ import annotations

import contextlib
import logging
import struct
from collections.abc import Iterator
from typing import Any

from hil.ecu.seed_key import key

STATUS_BITS = ("testFailed", "testFailedThisOperationCycle", "pendingDTC", "confirmedDTC",
               "testNotCompletedSinceLastClear", "testFailedSinceLastClear", "testNotCompletedThisOperationCycle",
               "warningIndicatorRequested")  # fmt: skip
EXTENDED_SESSION = 3
for _name in ("UdsClient", "Connection", "isotp"):  # udsoncan's and can-isotp's loggers: our errors say it once
    logging.getLogger(_name).addHandler(logging.NullHandler())


def _codec(did: dict[str, Any]):
    import udsoncan

    if did["type"] == "ascii":
        return udsoncan.AsciiCodec(did["bytes"])
    kind = "i" if did["type"] == "i32" else "B"

    class Words(udsoncan.DidCodec):
        def encode(self, value) -> bytes:
            return struct.pack(f">{did['count']}{kind}", *([value] if did["count"] == 1 else value))

        def decode(self, payload: bytes):
            words = struct.unpack(f">{did['count']}{kind}", payload)
            return words[0] if did["count"] == 1 else list(words)

        def __len__(self) -> int:
            return did["bytes"]

    return Words()


def client_config(doc: dict[str, Any]) -> dict[str, Any]:
    import udsoncan

    secret = int(doc["security"]["secret"], 16)
    config = dict(udsoncan.configs.default_client_config)
    config.update(
        data_identifiers={d["did"]: _codec(d) for d in doc["dids"]},
        security_algo=lambda level, seed, params=None: key(int.from_bytes(seed, "big"), secret).to_bytes(4, "big"),
        extended_data_size=1, request_timeout=5.0, p2_timeout=1.0,
        p2_star_timeout=doc["timing"]["p2_star_server_ms"] / 1e3 + 1.0,
    )  # fmt: skip
    return config


@contextlib.contextmanager
def connect(doc: dict[str, Any], bus_config, kernel: bool = False) -> Iterator[Any]:
    """A connected udsoncan Client: over the kernel's ISO-TP socket on the socketcan channel (`kernel`), else over
    can-isotp on the python-can bus `bus_config` (`hil.bench.bus_config.BusConfig`) names."""
    import isotp
    from udsoncan.client import Client
    from udsoncan.connections import IsoTPSocketConnection, PythonIsoTpConnection

    a = doc["addressing"]
    address = isotp.Address(isotp.AddressingMode.Normal_11bits, txid=a["request_id"], rxid=a["response_id"])
    bus = None
    if kernel:
        conn = IsoTPSocketConnection(bus_config.resolved().channel, address)
        conn.tpsock.set_opts(txpad=a["padding"])
    else:
        bus = bus_config.resolved().open()
        conn = PythonIsoTpConnection(isotp.CanStack(bus, address=address, params={"tx_padding": a["padding"]}))
    try:
        with Client(conn, config=client_config(doc)) as client:
            yield client
    finally:
        if bus is not None:
            bus.shutdown()


def read_dtcs(client, doc: dict[str, Any], mask: int = 0xFF) -> list[dict[str, Any]]:
    """The DTCs whose status matches `mask`, each with its status bits, snapshot (physical values) and
    extended data."""
    dids = {d["did"]: d for d in doc["dids"]}
    out = []
    for dtc in client.get_dtc_by_status_mask(mask).service_data.dtcs:
        status = dtc.status.get_byte_as_int()
        row = {"dtc": dtc.id_iso(), "status": status,
               "bits": [name for b, name in enumerate(STATUS_BITS) if status >> b & 1],
               "text": next((d["text"] for d in doc["dtcs"] if d["dtc"] == dtc.id), "")}  # fmt: skip
        snaps = client.get_dtc_snapshot_by_dtc_number(dtc.id, record_number=doc["snapshot"]["record"])
        row["snapshot"] = {dids[s.did]["name"]: physical(dids[s.did], s.data)
                           for d in snaps.service_data.dtcs for s in d.snapshots}  # fmt: skip
        extended = client.get_dtc_extended_data_by_dtc_number(dtc.id, 0xFF, data_size=1).service_data.dtcs[0]
        names = {e["record"]: e["name"] for e in doc["extended_data"]}
        row["extended"] = {names.get(e.record_number, str(e.record_number)): e.raw_data[0]
                           for e in extended.extended_data}  # fmt: skip
        out.append(row)
    return out


def physical(did: dict[str, Any], value):
    """A numeric DID's raw words in its unit (ascii values as they are)."""
    if did["type"] == "ascii":
        return value.rstrip()
    scale = did["scale"]
    return [v * scale for v in value] if isinstance(value, list) else value * scale


def read_dids(client, doc: dict[str, Any], names: list[str]) -> dict[str, Any]:
    dids = {d["name"]: d for d in doc["dids"]}
    chosen = [dids[n] for n in names] if names else list(dids.values())
    values = client.read_data_by_identifier([d["did"] for d in chosen]).service_data.values
    return {d["name"]: physical(d, values[d["did"]]) for d in chosen}


def write_did(client, doc: dict[str, Any], name: str, value: int) -> None:
    """Extended session, unlocked (the description's seed and key), then WriteDataByIdentifier."""
    did = next(d for d in doc["dids"] if d["name"] == name)
    client.change_session(EXTENDED_SESSION)
    client.unlock_security_access(doc["security"]["level"])
    client.write_data_by_identifier(did["did"], value)


def hard_reset(client) -> None:
    client.change_session(EXTENDED_SESSION)
    client.ecu_reset(1)
