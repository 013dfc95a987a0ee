"""Bus load of the periodic traffic, with worst-case bit stuffing."""

from __future__ import annotations

from typing import NamedTuple

import cantools

from dbc import BITRATE, database


def worst_case_frame_bits(dlc: int) -> int:
    """Classical CAN, 11-bit ID: 47 bits of frame and interframe space plus data,
    plus the worst-case stuff bits over the 34 + 8*dlc stuffable bits
    (Davis, Burns, Bril, Lukkien 2007, Eq. 2)."""
    return 8 * dlc + 47 + (34 + 8 * dlc - 1) // 4


class Row(NamedTuple):
    name: str
    frame_id: int
    cycle_ms: int
    dlc: int
    sender: str
    receivers: tuple[str, ...]
    bits: int
    load_pct: float


def rows(db: cantools.database.can.Database | None = None, bitrate: int = BITRATE) -> list[Row]:
    """The cyclic messages (the lockstep clock's OnEvent frames are the bench's, not the vehicle's)."""
    db = db or database()
    out = []
    for m in sorted(db.messages, key=lambda m: m.frame_id):
        if m.send_type == "OnEvent":
            continue
        bits = worst_case_frame_bits(m.length)
        load = 100.0 * bits * (1000.0 / m.cycle_time) / bitrate
        receivers = tuple(sorted({r for s in m.signals for r in s.receivers}))
        out.append(Row(m.name, m.frame_id, m.cycle_time, m.length, ",".join(m.senders), receivers, bits, load))
    return out


def report(bitrate: int = BITRATE) -> str:
    table = rows(bitrate=bitrate)
    lines = [
        f"{'message':<16}{'ID':>6}{'cycle':>8}{'DLC':>5}  {'sender':<8}{'receivers':<20}{'bits*':>6}{'load':>8}",
    ]
    for r in table:
        lines.append(
            f"{r.name:<16}{f'0x{r.frame_id:03X}':>6}{f'{r.cycle_ms} ms':>8}{r.dlc:>5}  {r.sender:<8}"
            f"{','.join(r.receivers):<20}{r.bits:>6}{r.load_pct:>7.2f}%"
        )
    total = sum(r.load_pct for r in table)
    lines.append(f"{'periodic traffic at ' + str(bitrate // 1000) + ' kbit/s':<71}{total:>7.2f}%  (target <= 30 %)")
    lines.append("* worst-case bits on the wire per frame: stuffing, CRC, ACK, EOF and interframe space included")
    return "\n".join(lines)


def total_load_pct(bitrate: int = BITRATE) -> float:
    return sum(r.load_pct for r in rows(bitrate=bitrate))
