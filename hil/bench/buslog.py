"""A bus log in the format its suffix names, as python-can's Logger chooses it (.log candump, .asc, .blf).

Frames are written with the time the bench gives them (simulated under the
lockstep clock, so that the same run gives the same log).  `close` is called
however the run ends, so an interrupted run keeps its log up to that point.
"""

from __future__ import annotations

import copy
from pathlib import Path

import can

FORMATS = (".log", ".asc", ".blf")


class LogError(ValueError):
    """The log file cannot be written (suffix or file system)."""


class BusLog:
    def __init__(self, path: Path, channel: str = "can0") -> None:
        if path.suffix.lower() not in FORMATS:
            raise LogError(f"--log {path}: the suffix must be one of {', '.join(FORMATS)}")
        try:
            self.writer = can.Logger(str(path))
        except OSError as exc:
            raise LogError(f"--log {path}: {exc.strerror}") from None
        self.channel = channel
        self.frames = 0

    def write(self, msg: can.Message, t_s: float, is_rx: bool) -> None:
        out = copy.copy(msg)
        out.timestamp, out.is_rx, out.channel = t_s, is_rx, self.channel
        self.writer.on_message_received(out)
        self.frames += 1

    def close(self) -> None:
        self.writer.stop()
