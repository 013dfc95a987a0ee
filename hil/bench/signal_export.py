"""A run's time series: every DBC signal decoded from the frames the plant saw (cantools, physical units) and
the plant's own traces, written as MDF 4 (asammdf: one channel group per message and one for the plant),
Parquet or CSV (tidy: one row per sample, `time_s, channel, value, unit`).

Channels are named `MESSAGE.Signal` (`BMS_STATUS.Bms_PackVoltage`) and `plant.NAME` (`plant.speed_kmh`);
time is seconds from the run's start; the MDF's start time is the log's wall-clock start (`hil.bench.buslog`).
"""

from __future__ import annotations

from collections import defaultdict
from datetime import UTC, datetime
from pathlib import Path

import can
import numpy as np

from dbc.fd import database as fd_database
from dbc.scaling import UNIT, Scales, database
from plant.trace import Trace
from plant.user_files import unwritable

FORMATS = (".mf4", ".parquet", ".csv")
PLANT_UNITS = {
    "speed_ref_kmh": "km/h", "speed_kmh": "km/h", "demand_nm": "Nm", "gamma": "1", "front_nm": "Nm",
    "rear_nm": "Nm", "v_dc": "V", "soc": "1", "battery_power_w": "W",
}  # fmt: skip


class SignalExportError(ValueError):
    """The time series cannot be written (suffix, a missing library, or the file system)."""


def check_signals_path(path: Path) -> None:
    """Before the run: a known suffix, and a directory to write into (not found out after a long run)."""
    if path.suffix.lower() not in FORMATS:
        raise SignalExportError(f"--signals {path}: the suffix must be one of {', '.join(FORMATS)}")
    why = unwritable(path)
    if why is not None:
        raise SignalExportError(f"--signals {why}")


class FrameRecorder:
    """Every frame the plant sends and receives, with its bench time (the interface of `BusLog.write`)."""

    def __init__(self) -> None:
        self.frames: dict[int, list[tuple[float, bytes]]] = defaultdict(list)

    def write(self, msg: can.Message, t_s: float, is_rx: bool) -> None:
        self.frames[msg.arbitration_id].append((t_s, bytes(msg.data)))

    def close(self) -> None:
        return None


class Tee:
    """One frame to a bus log and a recorder."""

    def __init__(self, *sinks) -> None:
        self.sinks = [s for s in sinks if s is not None]

    def write(self, msg: can.Message, t_s: float, is_rx: bool) -> None:
        for sink in self.sinks:
            sink.write(msg, t_s, is_rx)

    def close(self) -> None:
        for sink in self.sinks:
            sink.close()


Channels = dict[str, list[tuple[str, np.ndarray, np.ndarray, str]]]  # group -> (name, times, values, unit)


def channels(recorder: FrameRecorder, trace: Trace | None, scales: Scales = UNIT, fd: bool = False) -> Channels:
    """The decoded bus signals per message on the vehicle's wire, or its CAN FD variant's (`fd`: SecOC's freshness
    too, not its authenticator, a 64-bit field no float carries), frames that do not decode (faulty ones) left
    out; and the plant's traces."""
    db = fd_database(scales) if fd else database(scales)
    out: Channels = {}
    for frame_id, frames in sorted(recorder.frames.items()):
        try:
            message = db.get_message_by_frame_id(frame_id)
        except KeyError:
            continue
        times, rows = [], []
        for t_s, data in frames:
            try:
                rows.append(message.decode(data, decode_choices=False))
            except Exception:  # cantools on a faulted frame (bad length, bits): not a sample
                continue
            times.append(t_s)
        if not rows:
            continue
        t = np.asarray(times)
        out[message.name] = [
            (f"{message.name}.{s.name}", t, np.asarray([r[s.name] for r in rows], dtype=np.float64), s.unit or "")
            for s in message.signals
            if not s.name.endswith("_Mac")
        ]
    if trace is not None:
        out["plant"] = [
            (f"plant.{name}", trace.time_s, np.asarray(getattr(trace, name), dtype=np.float64), unit)
            for name, unit in PLANT_UNITS.items()
        ]
    return out


def write(path: Path, groups: Channels, start_unix_s: float) -> int:
    """The channels into `path` in the format its suffix names; the number of channels written."""
    check_signals_path(path)
    suffix = path.suffix.lower()
    try:
        if suffix == ".mf4":
            _write_mdf(path, groups, start_unix_s)
        else:
            _write_table(path, groups, suffix)
    except OSError as exc:
        raise SignalExportError(f"--signals {path}: {exc.strerror}") from None
    return sum(len(chs) for chs in groups.values())


def _write_mdf(path: Path, groups: Channels, start_unix_s: float) -> None:
    try:
        from asammdf import MDF, Signal
    except ImportError:
        raise SignalExportError(f"--signals {path}: MDF needs asammdf (pip install 'shuttle-hil[logs]')") from None
    mdf = MDF(version="4.10")
    mdf.header.start_time = datetime.fromtimestamp(start_unix_s, UTC)
    for group, chs in groups.items():
        mdf.append([Signal(v, t, name=name, unit=unit) for name, t, v, unit in chs], acq_name=group, comment=group)
    mdf.save(path, overwrite=True)


def _write_table(path: Path, groups: Channels, suffix: str) -> None:
    names, times, values, units = [], [], [], []
    for chs in groups.values():
        for name, t, v, unit in chs:
            names.append(np.full(len(t), name, dtype=object))
            units.append(np.full(len(t), unit, dtype=object))
            times.append(t)
            values.append(v)
    columns = {
        "time_s": np.concatenate(times), "channel": np.concatenate(names), "value": np.concatenate(values),
        "unit": np.concatenate(units),
    }  # fmt: skip
    if suffix == ".parquet":
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:
            why = "Parquet needs pyarrow (pip install 'shuttle-hil[sweep]')"
            raise SignalExportError(f"--signals {path}: {why}") from None
        pq.write_table(pa.table(columns), path)
        return
    with path.open("w", encoding="utf-8") as f:
        f.write("time_s,channel,value,unit\n")
        for t, name, v, unit in zip(*columns.values(), strict=True):
            f.write(f"{t:.6f},{name},{float(v)!r},{unit}\n")
