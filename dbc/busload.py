"""Bus load of the periodic traffic, with worst-case bit stuffing: the classical bus, and the CAN FD bus with its
two bit rates (`dbc.fd`)."""

from __future__ import annotations

from typing import NamedTuple

import cantools

from dbc import BITRATE, DATA_BITRATE, database

FD_ARBITRATION_BITS = 17  # SOF, identifier 11, RRS, IDE, FDF, res, BRS: at the nominal rate
FD_TAIL_BITS = 13  # CRC delimiter, ACK slot and delimiter, EOF 7, intermission 3: at the nominal rate


def worst_case_frame_bits(dlc: int) -> int:
    """Classical CAN, 11-bit ID: 47 bits of frame and interframe space plus data,
    plus the worst-case stuff bits over the 34 + 8*dlc stuffable bits
    (Davis, Burns, Bril, Lukkien 2007, Eq. 2)."""
    return 8 * dlc + 47 + (34 + 8 * dlc - 1) // 4


def fd_worst_case_frame_bits(n: int) -> tuple[int, int]:
    """A CAN FD frame with an 11-bit ID, `n` data bytes and the bit-rate switch (ISO 11898-1:2015): its bits at
    the nominal rate and at the data rate, worst case.

    Dynamic stuffing covers SOF to the end of the data field, 22 + 8n bits: at most (22 + 8n - 1) // 4 stuff bits,
    of which (17 - 1) // 4 fall before the switch; the data phase holds ESI and DLC (5), the data, the stuff count
    (3 bits Gray-coded and a parity bit) and the CRC (17 bits up to 16 data bytes, else 21), with a fixed stuff
    bit before the stuff count and after every fourth bit of stuff count and CRC (6, or 7 with CRC-21)."""
    stuff = (FD_ARBITRATION_BITS + 5 + 8 * n - 1) // 4
    stuff_nominal = (FD_ARBITRATION_BITS - 1) // 4
    crc, fixed = (17, 6) if n <= 16 else (21, 7)
    return FD_ARBITRATION_BITS + stuff_nominal + FD_TAIL_BITS, 5 + 8 * n + stuff - stuff_nominal + 4 + crc + fixed


class Row(NamedTuple):
    name: str
    frame_id: int
    cycle_ms: int
    dlc: int
    fd: bool
    sender: str
    receivers: tuple[str, ...]
    bits: int  # at the nominal rate
    data_bits: int  # at the data rate (CAN FD with BRS; 0 for a classical frame)
    frame_us: float
    load_pct: float


def rows(
    db: cantools.database.can.Database | None = None, bitrate: int = BITRATE, data_bitrate: int = DATA_BITRATE
) -> list[Row]:
    """The cyclic messages (the lockstep clock's OnEvent frames are the bench's, not the vehicle's)."""
    db = db or database()
    out = []
    for m in sorted(db.messages, key=lambda m: m.frame_id):
        if m.send_type == "OnEvent":
            continue
        bits, data_bits = fd_worst_case_frame_bits(m.length) if m.is_fd else (worst_case_frame_bits(m.length), 0)
        frame_us = 1e6 * (bits / bitrate + data_bits / data_bitrate)
        load = 100.0 * frame_us * 1e-6 * (1000.0 / m.cycle_time)
        receivers = tuple(sorted({r for s in m.signals for r in s.receivers}))
        out.append(Row(m.name, m.frame_id, m.cycle_time, m.length, m.is_fd, ",".join(m.senders), receivers, bits,
                       data_bits, frame_us, load))  # fmt: skip
    return out


def report(db: cantools.database.can.Database | None = None, bitrate: int = BITRATE,
           data_bitrate: int = DATA_BITRATE) -> str:  # fmt: skip
    table = rows(db, bitrate, data_bitrate)
    fd = any(r.fd for r in table)
    lines = [
        f"{'message':<16}{'ID':>6}{'cycle':>8}{'bytes':>6}  {'sender':<8}{'receivers':<20}{'bits*':>10}{'us':>7}"
        f"{'load':>8}",
    ]
    for r in table:
        bits = f"{r.bits}+{r.data_bits}" if r.fd else str(r.bits)
        lines.append(
            f"{r.name:<16}{f'0x{r.frame_id:03X}':>6}{f'{r.cycle_ms} ms':>8}{r.dlc:>6}  {r.sender:<8}"
            f"{','.join(r.receivers):<20}{bits:>10}{r.frame_us:>7.1f}{r.load_pct:>7.2f}%"
        )
    total = sum(r.load_pct for r in table)
    rates = f"{bitrate // 1000} / {data_bitrate // 1000} kbit/s" if fd else f"{bitrate // 1000} kbit/s"
    lines.append(f"{'periodic traffic at ' + rates:<81}{total:>7.2f}%  (target <= 30 %)")
    lines.append("* worst-case bits on the wire per frame: stuffing, CRC, ACK, EOF and interframe space included"
                 + ("; CAN FD: nominal + data phase" if fd else ""))  # fmt: skip
    return "\n".join(lines)


def total_load_pct(db: cantools.database.can.Database | None = None, bitrate: int = BITRATE,
                   data_bitrate: int = DATA_BITRATE) -> float:  # fmt: skip
    return sum(r.load_pct for r in rows(db, bitrate, data_bitrate))
