"""Which CAN bus a node opens: python-can's own conventions (`can.util.load_config`).

The fields given here (the command line's `-i/-c/-b/--fd/--data-bitrate/--timing/--bus-kwargs`) win;
python-can's configuration (`~/.canrc`, `~/.can`, `/etc/can.conf`, `CAN_CONFIG`) and environment
(`CAN_INTERFACE`, `CAN_CHANNEL`, `CAN_BITRATE`) fill every field left out; what is still missing then is
the bench's default: the in-process virtual bus at the DBC's bit rate (and, with `--fd`, its data bit rate).
"""

from __future__ import annotations

import logging
import uuid
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import can

from dbc import BITRATE, DATA_BITRATE

DEFAULT_INTERFACE = "virtual"
logger = logging.getLogger(__name__)


class BusOpenError(RuntimeError):
    """The interface or channel cannot be opened; the message says which and why."""


@dataclass(frozen=True)
class BusConfig:
    interface: str | None = None
    channel: str | int | None = None
    bitrate: int | None = None
    fd: bool | None = None
    data_bitrate: int | None = None
    timing: can.BitTiming | can.BitTimingFd | None = None
    kwargs: Mapping[str, Any] = field(default_factory=dict)  # passed to `can.Bus` as they are (--bus-kwargs)

    def _given(self) -> dict[str, Any]:
        named = {
            "interface": self.interface, "channel": self.channel, "bitrate": self.bitrate, "fd": self.fd,
            "data_bitrate": self.data_bitrate, "timing": self.timing,
        }  # fmt: skip
        return {**self.kwargs, **{k: v for k, v in named.items() if v is not None}}

    def resolved(self) -> BusConfig:
        """Every field filled: given, else python-can's configuration or environment, else the default."""
        given = self._given()
        if "interface" not in given:
            found = {**can.util.load_file_config(), **can.util.load_environment_config()}.get("interface")
            given["interface"] = found or DEFAULT_INTERFACE
        try:
            config = dict(can.util.load_config(config=given))
        except (can.CanInterfaceNotImplementedError, ValueError, TypeError) as exc:
            raise BusOpenError(f"python-can's bus configuration: {exc}") from None
        interface, channel, bitrate = config.pop("interface"), config.pop("channel", None), config.pop("bitrate", None)
        fd, data_bitrate, timing = config.pop("fd", None), config.pop("data_bitrate", None), config.pop("timing", None)
        data_bitrate = data_bitrate or (DATA_BITRATE if fd else None)
        return BusConfig(interface, channel, bitrate or BITRATE, fd, data_bitrate, timing, config)

    def own_channel(self) -> BusConfig:
        """The virtual bus without a channel gets one of its own, so that concurrent runs do not hear each other."""
        if self.interface == DEFAULT_INTERFACE and self.channel is None:
            return replace(self, channel=f"shuttle-hil-{uuid.uuid4().hex[:8]}")
        return self

    def open(self) -> can.BusABC:
        """A python-can bus with every resolved field (call on a resolved config)."""
        kwargs = self._given()
        logger.debug("opening can.Bus(%s)", ", ".join(f"{k}={v!r}" for k, v in kwargs.items()))
        try:
            return can.Bus(**kwargs)
        except (can.CanError, OSError, ValueError, TypeError, ImportError) as exc:
            where = f"{self.interface}" + (f" channel {self.channel}" if self.channel is not None else "")
            raise BusOpenError(f"cannot open the CAN bus ({where}): {exc}") from None
